/* A minimal start-up for the firmware tests: the vector table, the reset handler (copies .data,
 * clears .bss, enables the FPU where there is one), and ARM semihosting to print and to exit
 * (ARM "Semihosting for AArch32 and AArch64", operations SYS_WRITE0 0x04 and SYS_EXIT 0x18). */
#include <stdint.h>

#include "target.h"

extern uint32_t _estack, _sidata, _sdata, _edata, _sbss, _ebss;
int main(void);

static int semihost(int op, const void* arg) {
  register int r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

void target_print(const char* text) { (void)semihost(0x04, text); }

void target_exit(int status) {
  /* ADP_Stopped_ApplicationExit ends QEMU with status 0; ADP_Stopped_RunTimeErrorUnknown with 1. */
  for (;;) (void)semihost(0x18, (const void*)(uintptr_t)(status == 0 ? 0x20026u : 0x20023u));
}

static void fault(void) {
  target_print("fault\n");
  target_exit(1);
}

void reset_handler(void);
void reset_handler(void) {
  const uint32_t* from = &_sidata;
  uint32_t* to;
  for (to = &_sdata; to < &_edata;) *to++ = *from++;
  for (to = &_sbss; to < &_ebss;) *to++ = 0u;
#if defined(__ARM_FP)
  /* CPACR: full access to coprocessors 10 and 11 (the FPU) */
  *(volatile uint32_t*)0xE000ED88u |= 0xFu << 20;
  __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
  target_exit(main());
}

__attribute__((section(".vectors"), used)) static void (*const vectors[16])(void) = {
    (void (*)(void))(uintptr_t)&_estack, reset_handler, fault, fault, fault, fault, fault, 0, 0, 0, 0, fault, fault,
    0, fault, fault};
