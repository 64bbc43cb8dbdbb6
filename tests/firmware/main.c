/* The firmware test program: the exported header's self-test, then the compensation of a block
 * of test inputs, printed as the bits of every output so that the host can compare them with the
 * library's. Built with -DHEADER="model.h" -DINPUTS="inputs.h", and -DREAL=float|double or
 * -DFIXED for q31; -DBENCH=n builds the cost image instead: n compensations and nothing else. */
#include <stdint.h>

#include HEADER
#include INPUTS
#include "target.h"

#if !defined(BENCH)
static char* put_hex(char* p, uint32_t v) {
  int shift;
  for (shift = 28; shift >= 0; shift -= 4) *p++ = "0123456789abcdef"[(v >> shift) & 0xFu];
  *p++ = ' ';
  return p;
}
#endif

#if defined(FIXED)
typedef int16_t input_t;
typedef int32_t output_t;
typedef int32_t temp_t; /* 2^-16 deg C */
#define COMPENSATE gyrocal_compensate_q
#define COMPENSATE_T gyrocal_compensate_t_q
#else
typedef REAL input_t;
typedef REAL output_t;
typedef REAL temp_t;
#define COMPENSATE gyrocal_compensate
#define COMPENSATE_T gyrocal_compensate_t
#endif
/* Not inlined: its size and its instructions are the cost of compensation (for a thermal model,
 * with its offset at the sample's temperature: gyrocal_compensate_t, or _t_q). */
#if defined(TEST_THERMAL)
__attribute__((noinline)) unsigned compensate_one(const input_t* in, temp_t temp, output_t* out);
__attribute__((noinline)) unsigned compensate_one(const input_t* in, temp_t temp, output_t* out) {
  return COMPENSATE_T(in, temp, out);
}
#define TEMP(k) , test_temps_c[k]
#else
__attribute__((noinline)) unsigned compensate_one(const input_t* in, output_t* out);
__attribute__((noinline)) unsigned compensate_one(const input_t* in, output_t* out) { return COMPENSATE(in, out); }
#define TEMP(k)
#endif

#if defined(BENCH)
volatile unsigned sink;
volatile unsigned samples = BENCH; /* volatile: the loop is the same code for every count */
int main(void) {
  unsigned k;
  output_t out[3];
  for (k = 0; k < samples; ++k) sink = compensate_one(test_inputs[k % TEST_INPUTS] TEMP(k % TEST_INPUTS), out);
  return 0;
}
#else
int main(void) {
  char line[160];
  unsigned k, i;
  const int failures = gyrocal_self_test();
  char* p = line;
  p = put_hex(p, (uint32_t)failures);
  *p++ = '\n';
  *p = 0;
  target_print("self-test ");
  target_print(line);
  for (k = 0; k < TEST_INPUTS; ++k) {
    output_t out[3];
    const unsigned flags = compensate_one(test_inputs[k] TEMP(k), out);
    p = line;
    for (i = 0; i < 3u; ++i) {
#if defined(FIXED)
      p = put_hex(p, (uint32_t)out[i]);
#else
      union {
        REAL value;
        uint32_t words[sizeof(REAL) / 4];
      } bits;
      unsigned w;
      bits.value = out[i];
      for (w = sizeof(REAL) / 4; w > 0; --w) p = put_hex(p, bits.words[w - 1]);
#endif
    }
    p = put_hex(p, flags);
    *p++ = '\n';
    *p = 0;
    target_print(line);
  }
  target_print("end\n");
  return failures == 0 ? 0 : 1;
}
#endif
