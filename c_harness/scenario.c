#include "scenario.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static char *trim(char *s) {
  char *end;
  while (*s == ' ' || *s == '\t') s++;
  end = s + strlen(s);
  while (end > s && (end[-1] == ' ' || end[-1] == '\t' || end[-1] == '\n' || end[-1] == '\r')) *--end = '\0';
  return s;
}

/* Number of fields of `text` separated by `sep` (' ': runs of blanks). */
static int count_fields(const char *text, char sep) {
  int n = 0, in_field = 0;
  if (sep != ' ') {
    n = 1;
    for (; *text != '\0'; text++) n += (*text == sep);
    return n;
  }
  for (; *text != '\0'; text++) {
    int blank = (*text == ' ' || *text == '\t');
    if (!blank && !in_field) n++;
    in_field = !blank;
  }
  return n;
}

/* Parse `count` finite numbers separated by `sep`; returns 0, or the 1-based index of the
 * first field that is not a finite number. The caller has checked the field count. */
static int parse_numbers(char *text, char sep, double *out, int count) {
  char *p = text;
  int k;
  for (k = 0; k < count; k++) {
    char *end;
    errno = 0;
    out[k] = strtod(p, &end);
    if (end == p || errno == ERANGE || !isfinite(out[k])) return k + 1;
    p = end;
    while (*p == ' ' || *p == '\t') p++;
    if (*p == sep) p++;
    else if (*p != '\0' && sep != ' ') return k + 1;
  }
  return 0;
}

static int read_line(FILE *f, char *buf, size_t n, long *line, const char *path, char *err, size_t errlen) {
  if (fgets(buf, (int)n, f) == NULL) return 0;
  (*line)++;
  if (strchr(buf, '\n') == NULL && !feof(f)) {
    snprintf(err, errlen, "%s line %ld: line longer than %lu characters", path, *line, (unsigned long)n - 1);
    return -1;
  }
  return 1;
}

int scenario_read(const char *path, scenario_t *s, char *err, size_t errlen) {
  static const char *const keys[] = {"format", "arm_sha256", "control_period", "plant_substeps",
                                     "friction_step_time", "friction_step_scale", "mode", "initial_state"};
  enum { NKEYS = sizeof keys / sizeof keys[0] };
  int seen[NKEYS] = {0};
  char buf[HARNESS_MAX_LINE];
  long line = 0;
  int rc, k;
  FILE *f = fopen(path, "r");
  if (f == NULL) {
    snprintf(err, errlen, "%s: cannot open the scenario file (%s)", path, strerror(errno));
    return -1;
  }
  while ((rc = read_line(f, buf, sizeof buf, &line, path, err, errlen)) == 1) {
    char *text = trim(buf), *eq, *key, *value;
    double v[3 * MODEL_N];
    int want = 1;
    if (*text == '\0' || *text == '#') continue;
    eq = strchr(text, '=');
    if (eq == NULL) {
      snprintf(err, errlen, "%s line %ld: expected 'key = value', got '%s'", path, line, text);
      fclose(f);
      return -1;
    }
    *eq = '\0';
    key = trim(text);
    value = trim(eq + 1);
    for (k = 0; k < NKEYS && strcmp(key, keys[k]) != 0; k++) {}
    if (k == NKEYS) {
      snprintf(err, errlen, "%s line %ld: unknown key '%s'", path, line, key);
      fclose(f);
      return -1;
    }
    seen[k] = 1;
    if (k == 0) {
      if (strcmp(value, SCENARIO_FORMAT) != 0) {
        snprintf(err, errlen, "%s line %ld: format '%s', this harness reads '%s'", path, line, value, SCENARIO_FORMAT);
        fclose(f);
        return -1;
      }
      continue;
    }
    if (k == 1) {
      if (strlen(value) != 64) {
        snprintf(err, errlen, "%s line %ld: arm_sha256 must be 64 hex digits", path, line);
        fclose(f);
        return -1;
      }
      memcpy(s->arm_sha256, value, 65);
      continue;
    }
    if (k == 6) want = 3;
    if (k == 7) want = 3 * MODEL_N;
    if (count_fields(value, ' ') != want || parse_numbers(value, ' ', v, want) != 0) {
      snprintf(err, errlen, "%s line %ld: '%s' expects %d finite number(s), got '%s'", path, line, key, want, value);
      fclose(f);
      return -1;
    }
    switch (k) {
      case 2: s->control_period = v[0]; break;
      case 3: s->plant_substeps = (int)v[0]; break;
      case 4: s->friction_step_time = v[0]; break;
      case 5: s->friction_step_scale = v[0]; break;
      case 6: memcpy(s->mode, v, sizeof s->mode); break;
      default: memcpy(s->x0, v, sizeof s->x0); break;
    }
  }
  fclose(f);
  if (rc < 0) return -1;
  for (k = 0; k < NKEYS; k++) {
    if (!seen[k]) {
      snprintf(err, errlen, "%s: missing key '%s'", path, keys[k]);
      return -1;
    }
  }
  if (!(s->control_period > 0.0) || s->plant_substeps < 1) {
    snprintf(err, errlen, "%s: control_period must be > 0 and plant_substeps >= 1", path);
    return -1;
  }
  return 0;
}

int reference_open(reference_t *r, const char *path, char *err, size_t errlen) {
  int cols = 1, rc;
  const char *p;
  r->path = path;
  r->line = 0;
  r->file = fopen(path, "r");
  if (r->file == NULL) {
    snprintf(err, errlen, "%s: cannot open the reference table (%s)", path, strerror(errno));
    return -1;
  }
  rc = read_line(r->file, r->buf, sizeof r->buf, &r->line, path, err, errlen);
  if (rc == 0) snprintf(err, errlen, "%s: empty file, expected a header line 't,q_d0,...'", path);
  if (rc <= 0) { reference_close(r); return -1; }
  for (p = r->buf; *p != '\0'; p++) cols += (*p == ',');
  if (strncmp(r->buf, "t,", 2) != 0 || cols != REFERENCE_COLS) {
    snprintf(err, errlen, "%s line 1: expected a header of %d columns starting 't,' (t, q_d, qd_d, qdd_d, "
             "p_x, p_y, p_z for %d joints), got %d", path, REFERENCE_COLS, MODEL_N, cols);
    reference_close(r);
    return -1;
  }
  return 0;
}

int reference_next(reference_t *r, double *row, char *err, size_t errlen) {
  int cols, bad, rc = read_line(r->file, r->buf, sizeof r->buf, &r->line, r->path, err, errlen);
  char *text;
  if (rc <= 0) return rc;
  text = trim(r->buf);
  cols = count_fields(text, ',');
  if (cols != REFERENCE_COLS) {
    snprintf(err, errlen, "%s line %ld: expected %d columns, got %d", r->path, r->line, REFERENCE_COLS, cols);
    return -1;
  }
  bad = parse_numbers(text, ',', row, REFERENCE_COLS);
  if (bad != 0) {
    snprintf(err, errlen, "%s line %ld, column %d: not a finite number", r->path, r->line, bad);
    return -1;
  }
  return 1;
}

void reference_close(reference_t *r) {
  if (r->file != NULL) fclose(r->file);
  r->file = NULL;
}
