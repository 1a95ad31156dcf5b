// The weight function of the reference solver (singularity-free at r = 0):
// W(r) = re / (0.85 r + 0.15 re) - 1 for r < re, else 0.
#pragma once
#include "exec/hd.hpp"

namespace mps {

MPS_HD_INLINE real weight(real r, real re) { return r < re ? re / (0.85 * r + 0.15 * re) - 1.0 : 0.0; }

// Wendland C2 shape (1 - q)^4 (1 + 4q), q = r/re, and -dW/dr: the smooth kernel
// of particle shifting (its gradient vanishes at r = 0 and at re).
MPS_HD_INLINE real wendland(real r, real re) {
  const real q = r / re, a = 1.0 - q;
  return q < 1 ? a * a * a * a * (1.0 + 4.0 * q) : 0.0;
}
MPS_HD_INLINE real wendland_slope(real r, real re) {
  const real q = r / re, a = 1.0 - q;
  return q < 1 ? 20.0 * q * a * a * a / re : 0.0;
}

}  // namespace mps
