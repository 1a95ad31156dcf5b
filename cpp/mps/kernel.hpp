// The weight function of the reference solver (singularity-free at r = 0):
// W(r) = re / (0.85 r + 0.15 re) - 1 for r < re, else 0.
#pragma once
#include "exec/hd.hpp"

namespace mps {

// weight_inside: the same for r < re only (a branch-free caller masks the rest).
MPS_HD_INLINE real weight_inside(real r, real re) { return re / (0.85 * r + 0.15 * re) - 1.0; }
MPS_HD_INLINE real weight(real r, real re) { return r < re ? weight_inside(r, re) : 0.0; }

// Wendland C2 shape (1 - q)^4 (1 + 4q), q = r/re, and -dW/dr: the smooth kernel
// of particle shifting (its gradient vanishes at r = 0 and at re) and of the
// source's concentration. wendland_shape(q) is the shape for q < 1 only.
MPS_HD_INLINE real wendland_shape(real q) {
  const real a = 1.0 - q;
  return a * a * a * a * (1.0 + 4.0 * q);
}
MPS_HD_INLINE real wendland(real r, real re) {
  const real q = r / re;
  return q < 1 ? wendland_shape(q) : 0.0;
}
MPS_HD_INLINE real wendland_slope_inside(real r, real re) {
  const real q = r / re, a = 1.0 - q;
  return 20.0 * q * a * a * a / re;
}

}  // namespace mps
