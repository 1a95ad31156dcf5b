// The OpenMP execution backend: the same interface as exec/cuda.cuh.
// Every reduction and the sort are deterministic for a fixed thread count
// (static chunks, partial results combined in thread order), so a resumed run
// reproduces an uninterrupted one bit for bit.
#pragma once
#include <omp.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace mps {

struct Cpu {
  static constexpr const char* name = "cpu";
  // The neighbour list's cell scan in SIMD over float positions (neighbor_list.hpp).
  static constexpr bool vector_cell_scan = true;
  template <class T>
  using vector = std::vector<T>;

  static void set_threads(int n) {
    if (n > 0) omp_set_num_threads(n);
  }

  // Loops shorter than this run on the calling thread: waking the team costs
  // more than they do (the coarse multigrid levels are a few hundred cells).
  static constexpr int MIN_PARALLEL = 4096;

  // Guided chunks (large first, down to 512 items): the cell-sorted rows cost
  // unevenly (dummy rows nothing, water rows their neighbours), so static
  // halves would leave a thread idle; and small dynamic chunks hand a thread
  // other rows in each loop, so the solver's vectors are not in its cache
  // (dambreak3d: PPE solve 75 ms per step with dynamic chunks of 512, 57-61 guided).
  template <class F>
  static void for_each(int n, const F& f) {
    if (n < MIN_PARALLEL) {  // not even a one-thread team: the W-cycle makes thousands of these calls
      for (int i = 0; i < n; ++i) f(i);
      return;
    }
#pragma omp parallel for schedule(guided, 512)
    for (int i = 0; i < n; ++i) f(i);
  }

  // The same for loops over a few costly items (blocks of rows): parallel at
  // any length, one item at a time.
  template <class F>
  static void for_each_block(int n, const F& f) {
#pragma omp parallel for schedule(dynamic, 1)
    for (int i = 0; i < n; ++i) f(i);
  }

  // reduce(n, init, f, op) = op(...op(init, f(0))..., f(n-1)) in a fixed grouping.
  template <class T, class F, class Op>
  static T reduce(int n, T init, const F& f, const Op& op) {
    const int nt = omp_get_max_threads();
    std::vector<T> part(nt, init);
#pragma omp parallel num_threads(nt)
    {
      const int t = omp_get_thread_num(), m = omp_get_num_threads();
      const long lo = long(n) * t / m, hi = long(n) * (t + 1) / m;
      T acc = init;
      for (long i = lo; i < hi; ++i) acc = op(acc, f(int(i)));
      part[t] = acc;
    }
    T r = init;
    for (const T& p : part) r = op(r, p);
    return r;
  }

  // out[i] = sum of in[0..i-1]; out has n+1 entries, out[n] = total.
  static void exclusive_scan(const int* in, int* out, int n) {
    if (n < MIN_PARALLEL) {
      long run = 0;
      for (int i = 0; i < n; ++i) {
        out[i] = int(run);
        run += in[i];
      }
      out[n] = int(run);
      return;
    }
    const int nt = omp_get_max_threads();
    std::vector<long> part(nt + 1, 0);
#pragma omp parallel num_threads(nt)
    {
      const int t = omp_get_thread_num(), m = omp_get_num_threads();
      const long lo = long(n) * t / m, hi = long(n) * (t + 1) / m;
      long s = 0;
      for (long i = lo; i < hi; ++i) s += in[i];
      part[t + 1] = s;
#pragma omp barrier
#pragma omp single
      for (int k = 1; k <= nt; ++k) part[k] += part[k - 1];
      long run = part[t];
      for (long i = lo; i < hi; ++i) {
        out[i] = int(run);
        run += in[i];
      }
    }
    out[n] = int(part[nt]);
  }

  // Stable counting sort of keys in [0, num_keys]: perm[k] = index of the k-th
  // smallest key, keys_out = sorted keys. Per-thread histograms keep it stable.
  static void sort_by_key(const std::uint32_t* keys, std::uint32_t* keys_out, int* perm, int n,
                          std::uint32_t num_keys) {
    const int nt = omp_get_max_threads();
    const std::size_t nk = std::size_t(num_keys) + 1;
    std::vector<int> hist(nk * nt, 0);
#pragma omp parallel num_threads(nt)
    {
      const int t = omp_get_thread_num(), m = omp_get_num_threads();
      const long lo = long(n) * t / m, hi = long(n) * (t + 1) / m;
      int* h = hist.data() + nk * t;
      for (long i = lo; i < hi; ++i) h[keys[i]]++;
#pragma omp barrier
#pragma omp single
      {
        int run = 0;
        for (std::size_t k = 0; k < nk; ++k)
          for (int s = 0; s < nt; ++s) {
            int c = hist[nk * s + k];
            hist[nk * s + k] = run;
            run += c;
          }
      }
      for (long i = lo; i < hi; ++i) {
        int pos = h[keys[i]]++;
        perm[pos] = int(i);
        keys_out[pos] = keys[i];
      }
    }
  }

  // host[0..n) = v[offset..offset+n)
  template <class T>
  static void download(const vector<T>& v, T* host, int n, std::size_t offset) {
    std::memcpy(host, v.data() + offset, sizeof(T) * std::size_t(n));
  }
  static void synchronize() {}
  template <class T>
  static void upload(vector<T>& v, const T* host, int n) {
    if (int(v.size()) < n) v.resize(n);
    std::memcpy(v.data(), host, sizeof(T) * std::size_t(n));
  }
};

}  // namespace mps
