/* Shared helpers of the harness-parser targets: the input as a FILE, a refusal's message checked. */
#ifndef FUZZ_PARSER_H
#define FUZZ_PARSER_H
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "scenario.h"

#define FUZZ_PATH "fuzz-input"

/* The input bytes as a read-only stream, NUL bytes included (glibc >= 2.22 takes size 0). */
static FILE *fuzz_open(const uint8_t *data, size_t size) {
  static char empty[1];
  FILE *f = fmemopen(size > 0 ? (void *)(uintptr_t)data : empty, size, "r");
  if (f == NULL) {
    perror("fmemopen");
    abort();
  }
  return f;
}

/* -1 (refused) must come with a message that names the input. */
static void fuzz_require_message(int rc, const char *err) {
  if (rc < 0 && strstr(err, FUZZ_PATH) == NULL) {
    fprintf(stderr, "refused without a message naming the file: '%s'\n", err);
    abort();
  }
}
#endif
