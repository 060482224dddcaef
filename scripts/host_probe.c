/* The state of the core a benchmark ran on, for reading its figures (scripts/bench.sh compiles
 * and runs it next to the kernels, pinned to the same CPU). One JSON line:
 *   clock_ghz: the core clock, from a chain of dependent integer additions (one cycle each on
 *     the x86-64 cores of this decade, AMD's and Intel's);
 *   scalar_fp_adds_per_cycle: the throughput of scalar double additions (12 independent chains,
 *     more than latency x pipes), in cycles of that clock: 2 on Zen 3 to Zen 5 and on Intel cores
 *     since Skylake when the core is not shared, less when another thread takes the adder pipes.
 * A slower kernel at the same clock and adder throughput was held back by something else: the
 * host's sharing of caches or of the core's front end with another thread.
 * x86-64 only (GCC or Clang inline assembly). */
#include <stdio.h>
#include <time.h>

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

#define ADD8 "add $1,%0\n\tadd $1,%0\n\tadd $1,%0\n\tadd $1,%0\n\t" \
             "add $1,%0\n\tadd $1,%0\n\tadd $1,%0\n\tadd $1,%0\n\t"

int main(void) {
  /* The clock: 4e8 dependent additions, the fastest of 3 passes. */
  double clock_hz = 0.0;
  long x = 0;
  for (int pass = 0; pass < 3; ++pass) {
    const long n = 400000000;
    const double t0 = now();
    for (long i = 0; i < n; i += 16) __asm__ volatile(ADD8 ADD8 : "+r"(x));
    const double hz = (double)n / (now() - t0);
    if (hz > clock_hz) clock_hz = hz;
  }

  /* Scalar double additions, 12 independent chains. */
  double a0 = 1, a1 = 2, a2 = 3, a3 = 4, a4 = 5, a5 = 6, a6 = 7, a7 = 8, a8 = 9, a9 = 10, a10 = 11,
         a11 = 12; /* scalars, so that they stay in registers across the loop */
  const double d = 1e-300;
  const long m = 100000000;
  double t0 = now();
  for (long i = 0; i < m; ++i) {
    __asm__ volatile(
        "addsd %12,%0\n\taddsd %12,%1\n\taddsd %12,%2\n\taddsd %12,%3\n\t"
        "addsd %12,%4\n\taddsd %12,%5\n\taddsd %12,%6\n\taddsd %12,%7\n\t"
        "addsd %12,%8\n\taddsd %12,%9\n\taddsd %12,%10\n\taddsd %12,%11"
        : "+x"(a0), "+x"(a1), "+x"(a2), "+x"(a3), "+x"(a4), "+x"(a5), "+x"(a6), "+x"(a7), "+x"(a8),
          "+x"(a9), "+x"(a10), "+x"(a11)
        : "x"(d));
  }
  const double fp_adds = 12.0 * (double)m / (now() - t0) / clock_hz;

  const double sum = (double)x + a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7 + a8 + a9 + a10 + a11;
  if (sum == 0.0) return 1; /* never: keeps every chain's result live */
  printf("{\"what\":\"host\",\"clock_ghz\":%.3f,\"scalar_fp_adds_per_cycle\":%.2f}\n",
         clock_hz / 1e9, fp_adds);
  return 0;
}
