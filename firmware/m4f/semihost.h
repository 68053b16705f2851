#ifndef SEMIHOST_H
#define SEMIHOST_H
#include <stdint.h>
void semihost_write(const char *text);
void semihost_write_uint(uint32_t value);
void semihost_exit(int code);
#endif
