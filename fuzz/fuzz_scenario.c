/* libFuzzer target: the harness's scenario reader (c_harness/scenario.c) on arbitrary bytes.
 * Any input: no crash, no sanitizer finding; a refusal has a message naming the file; an
 * accepted scenario passes scenario_check (the bounds of the key table). */
#define _POSIX_C_SOURCE 200809L   /* fmemopen */
#include "fuzz_parser.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  scenario_t s;
  char err[HARNESS_ERR] = "";
  FILE *f = fuzz_open(data, size);
  const int rc = scenario_parse(f, FUZZ_PATH, &s, err, sizeof err);
  fclose(f);
  fuzz_require_message(rc, err);
  if (rc == 0 && scenario_check(&s, err, sizeof err) != 0) {
    fprintf(stderr, "scenario_parse accepted a scenario that scenario_check refuses: %s\n", err);
    abort();
  }
  return 0;
}
