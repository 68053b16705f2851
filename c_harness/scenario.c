#include "scenario.h"

#include <errno.h>
#include <stddef.h>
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

typedef struct {
  const char *name;
  int required;
  int count;        /* numbers expected; 0: a text value */
  double *dest;
  double lo, hi;    /* bounds, inclusive */
} scenario_key_t;

static int check_bounds(const scenario_key_t *k, const double *v) {
  int i;
  for (i = 0; i < k->count; i++)
    if (v[i] < k->lo || v[i] > k->hi) return -1;
  return 0;
}

/* the longest list of numbers a key takes */
#define SCENARIO_MAX_VALUES (3 * MODEL_N + SCENARIO_P_CAP + SCENARIO_PLANT_P_CAP)

void scenario_default_parameters(scenario_t *s) {
#if MODEL_P_SIZE > 0
  static const double p[] = MODEL_P_NOMINAL;
  memcpy(s->p, p, sizeof p);
#endif
#if MODEL_PLANT_P_SIZE > 0
  static const double plant_p[] = MODEL_PLANT_P_NOMINAL;
  memcpy(s->plant_p, plant_p, sizeof plant_p);
#endif
  (void)s;
}

int scenario_read(const char *path, scenario_t *s, char *err, size_t errlen) {
  double substeps = 0.0;
  scenario_key_t keys[] = {
      {"format", 1, 0, NULL, 0, 0},
      {"arm_sha256", 1, 0, NULL, 0, 0},
      {"control_period", 1, 1, &s->control_period, 1e-9, 1.0},
      {"plant_substeps", 1, 1, &substeps, 1, 1000},
      {"friction_step_time", 1, 1, &s->friction_step_time, 0, 1e9},
      {"friction_step_scale", 1, 1, &s->friction_step_scale, 0, 1e3},
      {"mode", 1, 3, s->mode, 0, 1},
      {"initial_state", 1, 3 * MODEL_N, s->x0, -1e9, 1e9},
      {"seed", 0, 1, &s->seed, 1, 9007199254740992.0},
      {"noise_x2", 0, 1, &s->noise_x2, 0, 1e6},
      {"noise_current", 0, 1, &s->noise_current, 0, 1e6},
      {"encoder_counts", 0, 1, &s->encoder_counts, 0, 1e12},
      {"payload_mass", 0, 1, &s->payload_mass, 0, 1e6},
      {"payload_time", 0, 1, &s->payload_time, 0, 1e9},
      {"friction_step2_time", 0, 1, &s->friction_step2_time, 0, 1e9},
      {"friction_step2_scale", 0, 1, &s->friction_step2_scale, 0, 1e3},
      {"voltage_limit", 0, 1, &s->voltage_limit, 0, 1e9},
      {"stuck_start", 0, 1, &s->stuck_start, 0, 1e9},
      {"stuck_periods", 0, 1, &s->stuck_periods, 0, 1e12},
      {"jitter", 0, 1, &s->jitter, 0, 1},
      {"log_every", 0, 1, &s->log_every, 1, 1e12},
      {"p_star_table", 0, 1, &s->p_star_table, 0, 1},
#if MODEL_P_SIZE > 0
      {"p", 0, MODEL_P_SIZE, s->p, 0, 1e12},
#endif
#if MODEL_PLANT_P_SIZE > 0
      {"plant_p", 0, MODEL_PLANT_P_SIZE, s->plant_p, 0, 1e12},
#endif
  };
  enum { NKEYS = sizeof keys / sizeof keys[0] };
  int seen[NKEYS] = {0};
  char buf[HARNESS_MAX_LINE];
  long line = 0;
  int rc, k;
  FILE *f;
  memset(s, 0, sizeof *s);
  s->seed = 1.0;
  s->friction_step2_scale = 1.0;
  s->log_every = 1.0;
  scenario_default_parameters(s);
  f = fopen(path, "r");
  if (f == NULL) {
    snprintf(err, errlen, "%s: cannot open the scenario file (%s)", path, strerror(errno));
    return -1;
  }
  while ((rc = read_line(f, buf, sizeof buf, &line, path, err, errlen)) == 1) {
    char *text = trim(buf), *eq, *key, *value;
    double v[SCENARIO_MAX_VALUES];
    if (*text == '\0' || *text == '#') continue;
    eq = strchr(text, '=');
    if (eq == NULL) {
      snprintf(err, errlen, "%s line %ld: expected 'key = value', got '%s'", path, line, text);
      break;
    }
    *eq = '\0';
    key = trim(text);
    value = trim(eq + 1);
    for (k = 0; k < NKEYS && strcmp(key, keys[k].name) != 0; k++) {}
    if (k == NKEYS) {
      snprintf(err, errlen, "%s line %ld: unknown key '%s'", path, line, key);
      break;
    }
    if (seen[k]) {
      snprintf(err, errlen, "%s line %ld: key '%s' given twice", path, line, key);
      break;
    }
    seen[k] = 1;
    if (k == 0 && strcmp(value, SCENARIO_FORMAT) != 0) {
      snprintf(err, errlen, "%s line %ld: format '%s', this harness reads '%s'", path, line, value, SCENARIO_FORMAT);
      break;
    }
    if (k == 1) {
      if (strlen(value) != 64 || strspn(value, "0123456789abcdef") != 64) {
        snprintf(err, errlen, "%s line %ld: arm_sha256 must be 64 lower-case hex digits", path, line);
        break;
      }
      memcpy(s->arm_sha256, value, 65);
    }
    if (keys[k].count == 0) continue;
    if (count_fields(value, ' ') != keys[k].count || parse_numbers(value, ' ', v, keys[k].count) != 0) {
      snprintf(err, errlen, "%s line %ld: '%s' expects %d finite number(s), got '%s'", path, line, key,
               keys[k].count, value);
      break;
    }
    if (check_bounds(&keys[k], v) != 0) {
      snprintf(err, errlen, "%s line %ld: '%s' = %s is outside [%g, %g]", path, line, key, value, keys[k].lo,
               keys[k].hi);
      break;
    }
    memcpy(keys[k].dest, v, (size_t)keys[k].count * sizeof v[0]);
  }
  fclose(f);
  if (rc != 0) return -1;   /* 1: left the loop on an error; -1: a line too long */
  for (k = 0; k < NKEYS; k++) {
    if (keys[k].required && !seen[k]) {
      snprintf(err, errlen, "%s: missing key '%s'", path, keys[k].name);
      return -1;
    }
  }
  s->plant_substeps = (int)substeps;
  if (substeps != (double)s->plant_substeps || s->encoder_counts != floor(s->encoder_counts) ||
      s->stuck_periods != floor(s->stuck_periods) || s->log_every != floor(s->log_every) ||
      s->p_star_table != floor(s->p_star_table)) {
    snprintf(err, errlen, "%s: plant_substeps, encoder_counts, stuck_periods, log_every and p_star_table must be "
             "integers", path);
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
  if (strcmp(trim(r->buf), MODEL_REFERENCE_HEADER) != 0) {
    snprintf(err, errlen, "%s line 1: expected the header '%.200s' (%d columns, units in brackets), got '%.200s' "
             "(%d columns)", path, MODEL_REFERENCE_HEADER, REFERENCE_COLS, r->buf, cols);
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
