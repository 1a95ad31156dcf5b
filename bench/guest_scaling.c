// What one and two cores of this machine give, without mpsflow: the ceilings
// that `mpsflow bench`'s thread speed-up meets on a shared virtual machine.
//
//     gcc -O3 -march=native -fopenmp bench/guest_scaling.c -o /tmp/guest_scaling && /tmp/guest_scaling
//
// Three loops, each run on one thread and then on two (every thread the same
// work), alternated `TRIALS` times so that the guest's drift falls on both:
//   latency   four independent multiply-add chains, no memory: a core's clock
//   L1 loads  sums of a 16 KB array in eight vector accumulators: bound by a
//             core's load ports, so it also sees a neighbour on the same
//             physical core (SMT sibling or another tenant)
//   triad     a[i] = b[i] + s c[i] over 3 x 64 MB: the memory bandwidth
// Prints each trial's scaling (two threads' total rate over one thread's) and
// the median; docs/performance.md quotes it beside the benchmark runs.
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>

enum { TRIALS = 7, L1_FLOATS = 4096, TRIAD_DOUBLES = 8 << 20 };

static double latency(long n) {
  double a = 1.0000001, b = 1e-9, x0 = 1, x1 = 2, x2 = 3, x3 = 4;
  for (long i = 0; i < n; ++i) {
    x0 = x0 * a + b; x1 = x1 * a + b; x2 = x2 * a + b; x3 = x3 * a + b;
    __asm__ volatile("" : "+x"(x0), "+x"(x1), "+x"(x2), "+x"(x3));  // keep the chains
  }
  return x0 + x1 + x2 + x3;
}

static double l1_loads(long reps) {
  float a[L1_FLOATS] __attribute__((aligned(64)));
  for (int i = 0; i < L1_FLOATS; ++i) a[i] = i * 1e-6f;
  float s[64] = {0};
  for (long r = 0; r < reps; ++r) {
    for (int i = 0; i < L1_FLOATS; i += 64)
      for (int k = 0; k < 64; ++k) s[k] += a[i + k];
    __asm__ volatile("" : : "r"(a) : "memory");  // reread the array every pass
  }
  double t = 0;
  for (int k = 0; k < 64; ++k) t += s[k];
  return t;
}

static double *ta, *tb, *tc;
static double triad(long reps) {  // each thread its own slice of the arrays (first touched by it)
  const int t = omp_get_thread_num(), m = omp_get_num_threads();
  const long lo = (long)TRIAD_DOUBLES * t / m, hi = (long)TRIAD_DOUBLES * (t + 1) / m;
  for (long r = 0; r < reps * m; ++r)  // the same bytes per thread as one thread over all
    for (long i = lo; i < hi; ++i) ta[i] = tb[i] + 0.5 * tc[i];
  return ta[lo];
}

// Seconds for fn(work) on nt threads, each thread the same work.
static double timed(double (*fn)(long), long work, int nt) {
  double t0 = omp_get_wtime(), sink = 0;
#pragma omp parallel num_threads(nt) reduction(+ : sink)
  sink += fn(work);
  const double t = omp_get_wtime() - t0;
  if (sink == 12345.678) printf("!");  // keeps the result alive
  return t;
}

static int by_value(const void* x, const void* y) {
  const double a = *(const double*)x, b = *(const double*)y;
  return (a > b) - (a < b);
}

static void measure(const char* name, double (*fn)(long), long work, const char* unit, double units) {
  double scaling[TRIALS], rate[TRIALS];
  printf("%-9s", name);
  for (int k = 0; k < TRIALS; ++k) {
    const double t1 = timed(fn, work, 1), t2 = timed(fn, work, 2);
    scaling[k] = 2 * t1 / t2;
    rate[k] = units / t1;
    printf(" %.2f", scaling[k]);
  }
  qsort(scaling, TRIALS, sizeof(double), by_value);
  qsort(rate, TRIALS, sizeof(double), by_value);
  printf("  median %.2fx (one thread %.1f %s)\n", scaling[TRIALS / 2], rate[TRIALS / 2], unit);
}

int main(void) {
  ta = malloc(sizeof(double) * TRIAD_DOUBLES);
  tb = malloc(sizeof(double) * TRIAD_DOUBLES);
  tc = malloc(sizeof(double) * TRIAD_DOUBLES);
#pragma omp parallel for num_threads(2) schedule(static)
  for (long i = 0; i < TRIAD_DOUBLES; ++i) ta[i] = tb[i] = tc[i] = 1.0;
  printf("speed-up from one to two threads, %d alternated trials each\n", TRIALS);
  const long chains = 50000000, passes = 1000000, sweeps = 4;
  measure("latency", latency, chains, "G multiply-adds/s", 4.0 * chains / 1e9);
  measure("L1 loads", l1_loads, passes, "G floats/s", (double)passes * L1_FLOATS / 1e9);
  measure("triad", triad, sweeps, "GB/s", 24.0 * sweeps * TRIAD_DOUBLES / 1e9);
  free(ta); free(tb); free(tc);
  return 0;
}
