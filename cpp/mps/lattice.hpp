// n0, lambda0 and |F0| from the ideal lattice, computed once on the host.
#pragma once
#include <cmath>

#include "mps/kernel.hpp"
#include "mps/params.hpp"

namespace mps {

struct LatticeConstants {
  real n0_n, n0_lap, lambda0, f0, c0, c0_source;
};

// Sums over the neighbours of the origin particle of a full square/cubic lattice;
// |F0| uses the half lattice of a flat free surface (neighbours at height <= 0).
inline LatticeConstants lattice_constants(int dim, real l0, real re_n, real re_lap, real re_c) {
  const int m = int(std::ceil(std::fmax(std::fmax(re_n, re_lap), re_c) / l0)) + 1;
  const int mz = dim == 3 ? m : 0;
  real c0 = 0, c0_source = 0, n_n = 0, n_lap = 0, wr2 = 0, fx = 0, fy = 0, fz = 0, n_half = 0;
  for (int a = -m; a <= m; ++a)
    for (int b = -m; b <= m; ++b)
      for (int c = -mz; c <= mz; ++c) {
        if (a == 0 && b == 0 && c == 0) continue;
        const real x = a * l0, y = b * l0, z = c * l0;
        const real r = std::sqrt(x * x + y * y + z * z);
        n_n += weight(r, re_n);
        c0 += wendland(r, re_n);
        if (re_c > 0) c0_source += wendland(r, re_c);
        const real wl = weight(r, re_lap);
        n_lap += wl;
        wr2 += wl * r * r;
        const bool below = dim == 3 ? c <= 0 : b <= 0;  // vertical axis is the last one
        if (below && r < re_n) {
          const real w = weight(r, re_n);
          n_half += w;
          fx -= x / r * w;
          fy -= y / r * w;
          fz -= z / r * w;
        }
      }
  LatticeConstants k;
  k.n0_n = n_n;
  k.n0_lap = n_lap;
  k.lambda0 = wr2 / n_lap;
  k.c0 = c0;
  k.c0_source = c0_source;
  k.f0 = dim / n_n * std::sqrt(fx * fx + fy * fy + fz * fz);
  return k;
}

inline void complete(Params& p) {
  const LatticeConstants k = lattice_constants(p.dim, p.l0, p.re_n, p.re_lap, p.re_c);
  p.n0_n = k.n0_n;
  p.n0_lap = k.n0_lap;
  p.lambda0 = k.lambda0;
  p.f0 = k.f0;
  p.c0 = k.c0;
  p.c0_source = k.c0_source;
}

}  // namespace mps
