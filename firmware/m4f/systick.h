/* SysTick as a cycle counter: under QEMU with -icount shift=0 each instruction advances virtual
 * time by 1 ns, and SysTick counts the 25 MHz processor clock of mps2, so one tick is a fixed
 * number of instructions (calibrated by main.c against a block of known length). */
#ifndef SYSTICK_H
#define SYSTICK_H
#include <stdint.h>
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
static inline void systick_start(void) {
  SYST_RVR = 0x00FFFFFFu;
  SYST_CVR = 0u;
  SYST_CSR = 5u;   /* enable, processor clock, no interrupt */
}
static inline uint32_t systick_now(void) { return SYST_CVR; }
static inline uint32_t systick_elapsed(uint32_t start, uint32_t stop) { return (start - stop) & 0x00FFFFFFu; }
#endif
