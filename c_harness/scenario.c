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
 * first field that is not a finite number (text glued to a number, `1.0xyz`, counts as not one).
 * The caller has checked the field count. */
static int parse_numbers(char *text, char sep, double *out, int count) {
  char *p = text;
  int k;
  for (k = 0; k < count; k++) {
    char *end;
    errno = 0;
    out[k] = strtod(p, &end);
    if (end == p || errno == ERANGE || !isfinite(out[k])) return k + 1;
    if (*end != '\0' && *end != ' ' && *end != '\t' && *end != sep) return k + 1;
    p = end;
    while (*p == ' ' || *p == '\t') p++;
    if (*p == sep && sep != ' ') p++;
    else if (*p != '\0' && sep != ' ') return k + 1;
  }
  return *p == '\0' ? 0 : count;
}

/* One line into buf (without its '\n'); 1: a line, 0: end of file, -1: error (message in err).
 * Read byte by byte so that a NUL byte is reported as such. */
static int read_line(FILE *f, char *buf, size_t n, long *line, const char *path, char *err, size_t errlen) {
  size_t len = 0;
  int c = getc(f);
  if (c == EOF) {
    if (!ferror(f)) return 0;
    snprintf(err, errlen, "%s line %ld: read error", path, *line + 1);
    return -1;
  }
  (*line)++;
  for (; c != EOF; c = getc(f)) {
    if (c == '\0') {
      snprintf(err, errlen, "%s line %ld: NUL byte at column %lu: expected a text file", path, *line,
               (unsigned long)len + 1);
      return -1;
    }
    if (c == '\n') break;
    if (len + 1 >= n) {
      snprintf(err, errlen, "%s line %ld: line longer than %lu characters", path, *line, (unsigned long)n - 1);
      return -1;
    }
    buf[len++] = (char)c;
  }
  buf[len] = '\0';
  if (ferror(f)) {
    snprintf(err, errlen, "%s line %ld: read error", path, *line);
    return -1;
  }
  return 1;
}

enum { KEY_TEXT, KEY_REAL, KEY_WHOLE /* an integer held in a double */, KEY_INT /* an int field */ };

typedef struct {
  const char *name;
  int required;
  size_t offset;    /* of the field in scenario_t */
  size_t size;      /* of the field, B */
  int count;        /* numbers expected; 0: a text value */
  double lo, hi;    /* bounds, inclusive */
  int kind;
} scenario_key_t;

/* offset and size of a field (the size: checked against codegen/simulation/scenario_fields.py) */
#define AT(field) offsetof(scenario_t, field), sizeof(((scenario_t *)0)->field)
/* The one place of every key's bounds: scenario_read checks each line, scenario_check a struct. */
static const scenario_key_t KEYS[] = {
    {"format", 1, 0, 0, 0, 0, 0, KEY_TEXT},
    {"arm_sha256", 1, AT(arm_sha256), 0, 0, 0, KEY_TEXT},
    {"control_period", 1, AT(control_period), 1, 1e-9, 1.0, KEY_REAL},
    {"plant_substeps", 1, AT(plant_substeps), 1, 1, 1000, KEY_INT},
    {"friction_step_time", 1, AT(friction_step_time), 1, 0, 1e9, KEY_REAL},
    {"friction_step_scale", 1, AT(friction_step_scale), 1, 0, 1e3, KEY_REAL},
    {"mode", 1, AT(mode), 3, 0, 1, KEY_REAL},
    {"initial_state", 1, AT(x0), 3 * MODEL_N, -1e9, 1e9, KEY_REAL},
    {"seed", 0, AT(seed), 1, 1, 9007199254740992.0, KEY_WHOLE},
    {"noise_x2", 0, AT(noise_x2), 1, 0, 1e6, KEY_REAL},
    {"noise_current", 0, AT(noise_current), 1, 0, 1e6, KEY_REAL},
    {"encoder_counts", 0, AT(encoder_counts), 1, 0, 1e12, KEY_WHOLE},
    {"payload_mass", 0, AT(payload_mass), 1, 0, 1e6, KEY_REAL},
    {"payload_time", 0, AT(payload_time), 1, 0, 1e9, KEY_REAL},
    {"friction_step2_time", 0, AT(friction_step2_time), 1, 0, 1e9, KEY_REAL},
    {"friction_step2_scale", 0, AT(friction_step2_scale), 1, 0, 1e3, KEY_REAL},
    {"voltage_limit", 0, AT(voltage_limit), 1, 0, 1e9, KEY_REAL},
    {"stuck_start", 0, AT(stuck_start), 1, 0, 1e9, KEY_REAL},
    {"stuck_periods", 0, AT(stuck_periods), 1, 0, 1e12, KEY_WHOLE},
    {"jitter", 0, AT(jitter), 1, 0, 1, KEY_REAL},
    {"log_every", 0, AT(log_every), 1, 1, 1e12, KEY_WHOLE},
    {"p_star_table", 0, AT(p_star_table), 1, 0, 1, KEY_WHOLE},
    {"jitter_mean", 0, AT(jitter_mean), 1, 0, 1, KEY_WHOLE},
#if MODEL_P_SIZE > 0
    {"p", 0, AT(p), MODEL_P_SIZE, 0, 1e12, KEY_REAL},
#endif
#if MODEL_PLANT_P_SIZE > 0
    {"plant_p", 0, AT(plant_p), MODEL_PLANT_P_SIZE, 0, 1e12, KEY_REAL},
#endif
};
/* the longest list of numbers a key takes */
#define SCENARIO_MAX_VALUES (3 * MODEL_N + SCENARIO_P_CAP + SCENARIO_PLANT_P_CAP)
enum { NKEYS = sizeof KEYS / sizeof KEYS[0] };

int scenario_key_info(int i, const char **name, long *offset, long *size, int *count, double *lo, double *hi, int *kind,
                      int *required) {
  if (i < 0 || i >= NKEYS) return 0;
  *name = KEYS[i].name;
  *offset = (long)KEYS[i].offset;
  *size = (long)KEYS[i].size;
  *count = KEYS[i].count;
  *lo = KEYS[i].lo;
  *hi = KEYS[i].hi;
  *kind = KEYS[i].kind;
  *required = KEYS[i].required;
  return 1;
}

/* The shortest %g form that reads back as v. */
static const char *shortest(double v, char *buf, size_t len) {
  int digits;
  for (digits = 6; digits < 17; digits++) {
    snprintf(buf, len, "%.*g", digits, v);
    if (strtod(buf, NULL) == v) return buf;
  }
  snprintf(buf, len, "%.17g", v);
  return buf;
}

/* 0 when every value of key k is finite, within its bounds and whole if it must be; else -1 with
 * "'key' = v is outside [lo, hi]" (or "must be an integer") in msg. */
static int key_check(const scenario_key_t *k, const double *v, char *msg, size_t len) {
  char at[32] = "", value[32], lo[32], hi[32];
  int i;
  for (i = 0; i < k->count; i++) {
    const int in = v[i] >= k->lo && v[i] <= k->hi, whole = k->kind == KEY_REAL || v[i] == floor(v[i]);
    if (in && whole) continue;
    if (k->count > 1) snprintf(at, sizeof at, " (number %d)", i + 1);
    shortest(v[i], value, sizeof value);
    if (!in)
      snprintf(msg, len, "'%s'%s = %s is outside [%s, %s]", k->name, at, value, shortest(k->lo, lo, sizeof lo),
               shortest(k->hi, hi, sizeof hi));
    else
      snprintf(msg, len, "'%s'%s = %s must be an integer", k->name, at, value);
    return -1;
  }
  return 0;
}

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

static void key_load(const scenario_t *s, const scenario_key_t *k, double *v) {
  const char *field = (const char *)s + k->offset;
  if (k->kind == KEY_INT) v[0] = (double)*(const int *)(const void *)field;
  else memcpy(v, field, (size_t)k->count * sizeof *v);
}

static void key_store(scenario_t *s, const scenario_key_t *k, const double *v) {
  char *field = (char *)s + k->offset;
  if (k->kind == KEY_INT) *(int *)(void *)field = (int)v[0];   /* checked: a whole number in [lo, hi] */
  else memcpy(field, v, (size_t)k->count * sizeof *v);
}

int scenario_check(const scenario_t *s, char *err, size_t errlen) {
  double v[SCENARIO_MAX_VALUES];
  int k;
  if (memchr(s->arm_sha256, '\0', sizeof s->arm_sha256) == NULL || strlen(s->arm_sha256) != 64 ||
      strspn(s->arm_sha256, "0123456789abcdef") != 64) {
    snprintf(err, errlen, "scenario: arm_sha256 must be 64 lower-case hex digits");
    return -1;
  }
  for (k = 0; k < NKEYS; k++) {
    char msg[HARNESS_ERR];
    if (KEYS[k].kind == KEY_TEXT) continue;
    key_load(s, &KEYS[k], v);
    if (key_check(&KEYS[k], v, msg, sizeof msg) != 0) {
      snprintf(err, errlen, "scenario: %s", msg);
      return -1;
    }
  }
  return 0;
}

/* The value of one 'key = value' line of key k into *s; 0, or -1 with the message in msg. */
static int scenario_value(scenario_t *s, const scenario_key_t *k, char *value, char *msg, size_t len) {
  double v[SCENARIO_MAX_VALUES];
  if (strcmp(k->name, "format") == 0 && strcmp(value, SCENARIO_FORMAT) != 0) {
    snprintf(msg, len, "format '%s', this harness reads '%s'", value, SCENARIO_FORMAT);
    return -1;
  }
  if (strcmp(k->name, "arm_sha256") == 0) {
    if (strlen(value) != 64 || strspn(value, "0123456789abcdef") != 64) {
      snprintf(msg, len, "arm_sha256 must be 64 lower-case hex digits");
      return -1;
    }
    memcpy(s->arm_sha256, value, 65);
  }
  if (k->kind == KEY_TEXT) return 0;
  if (count_fields(value, ' ') != k->count || parse_numbers(value, ' ', v, k->count) != 0) {
    snprintf(msg, len, "'%s' expects %d finite number(s), got '%s'", k->name, k->count, value);
    return -1;
  }
  if (key_check(k, v, msg, len) != 0) return -1;
  key_store(s, k, v);
  return 0;
}

int scenario_parse(FILE *f, const char *path, scenario_t *s, char *err, size_t errlen) {
  int seen[NKEYS] = {0};
  char buf[HARNESS_MAX_LINE], msg[HARNESS_ERR];
  long line = 0;
  int rc, k;
  memset(s, 0, sizeof *s);
  s->seed = 1.0;
  s->friction_step2_scale = 1.0;
  s->log_every = 1.0;
  scenario_default_parameters(s);
  while ((rc = read_line(f, buf, sizeof buf, &line, path, err, errlen)) == 1) {
    char *text = trim(buf), *eq, *key;
    if (*text == '\0' || *text == '#') continue;
    eq = strchr(text, '=');
    if (eq == NULL) {
      snprintf(err, errlen, "%s line %ld: expected 'key = value', got '%s'", path, line, text);
      return -1;
    }
    *eq = '\0';
    key = trim(text);
    for (k = 0; k < NKEYS && strcmp(key, KEYS[k].name) != 0; k++) {}
    if (k == NKEYS) {
      snprintf(err, errlen, "%s line %ld: unknown key '%s'", path, line, key);
      return -1;
    }
    if (seen[k]) {
      snprintf(err, errlen, "%s line %ld: key '%s' given twice", path, line, key);
      return -1;
    }
    seen[k] = 1;
    if (scenario_value(s, &KEYS[k], trim(eq + 1), msg, sizeof msg) != 0) {
      snprintf(err, errlen, "%s line %ld: %s", path, line, msg);
      return -1;
    }
  }
  if (rc != 0) return -1;   /* a line too long, a NUL byte, a read error */
  for (k = 0; k < NKEYS; k++) {
    if (KEYS[k].required && !seen[k]) {
      snprintf(err, errlen, "%s: missing key '%s'", path, KEYS[k].name);
      return -1;
    }
  }
  if (scenario_check(s, msg, sizeof msg) != 0) {
    snprintf(err, errlen, "%s: %s", path, msg);
    return -1;
  }
  return 0;
}

int scenario_read(const char *path, scenario_t *s, char *err, size_t errlen) {
  int rc;
  FILE *f = fopen(path, "r");
  if (f == NULL) {
    snprintf(err, errlen, "%s: cannot open the scenario file (%s)", path, strerror(errno));
    return -1;
  }
  rc = scenario_parse(f, path, s, err, errlen);
  fclose(f);
  return rc;
}

int reference_attach(reference_t *r, FILE *f, const char *path, char *err, size_t errlen) {
  int cols = 1, rc;
  const char *p;
  r->path = path;
  r->line = 0;
  r->file = f;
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

int reference_open(reference_t *r, const char *path, char *err, size_t errlen) {
  FILE *f = fopen(path, "r");
  if (f == NULL) {
    r->file = NULL;
    snprintf(err, errlen, "%s: cannot open the reference table (%s)", path, strerror(errno));
    return -1;
  }
  return reference_attach(r, f, path, err, errlen);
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
