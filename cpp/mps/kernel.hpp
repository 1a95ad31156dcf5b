// The weight function of the reference solver (singularity-free at r = 0):
// W(r) = re / (0.85 r + 0.15 re) - 1 for r < re, else 0.
#pragma once
#include "exec/hd.hpp"

namespace mps {

MPS_HD_INLINE real weight(real r, real re) { return r < re ? re / (0.85 * r + 0.15 * re) - 1.0 : 0.0; }

}  // namespace mps
