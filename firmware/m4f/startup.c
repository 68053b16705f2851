/* Minimal Cortex-M4F start-up for QEMU mps2-an386: vector table, FPU enable, .bss clear,
 * main(), and ARM semihosting for output and the exit code. No vendor SDK, no libc start files. */
#include <stdint.h>

#include "semihost.h"

extern uint32_t _stack_top, _bss_start, _bss_end;
int main(void);
void reset_handler(void);
static void fault_handler(void);

#define HANDLER(f) ((uintptr_t)(f))
__attribute__((section(".isr_vector"), used)) static const uintptr_t vectors[16] = {
    (uintptr_t)&_stack_top, HANDLER(reset_handler), HANDLER(fault_handler), HANDLER(fault_handler),
    HANDLER(fault_handler), HANDLER(fault_handler), HANDLER(fault_handler), 0, 0, 0, 0,
    HANDLER(fault_handler), HANDLER(fault_handler), 0, HANDLER(fault_handler), HANDLER(fault_handler),
};

static uint32_t semihost_call(uint32_t op, uint32_t arg) {
  register uint32_t r0 __asm__("r0") = op;
  register uint32_t r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

void semihost_write(const char *text) { (void)semihost_call(0x04u, (uint32_t)text); }

void semihost_exit(int code) {
  /* SYS_EXIT: ADP_Stopped_ApplicationExit -> QEMU exit status 0; RunTimeErrorUnknown -> 1 */
  (void)semihost_call(0x18u, code == 0 ? 0x20026u : 0x20023u);
  for (;;) {}
}

void semihost_write_uint(uint32_t value) {
  char buf[12];
  int i = 11;
  buf[i] = '\0';
  do {
    buf[--i] = (char)('0' + value % 10u);
    value /= 10u;
  } while (value != 0u && i > 0);
  semihost_write(&buf[i]);
}

static void fault_handler(void) {
  semihost_write("fault\n");
  semihost_exit(1);
}

void reset_handler(void) {
  volatile uint32_t *const cpacr = (volatile uint32_t *)0xE000ED88u;
  uint32_t *p;
  *cpacr |= 0xFu << 20;   /* CP10, CP11 full access: the FPU */
  __asm__ volatile("dsb\n isb" ::: "memory");
  for (p = &_bss_start; p < &_bss_end; p++) *p = 0u;
  semihost_exit(main());
}
