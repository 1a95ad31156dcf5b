// Raw views of the particle arrays handed to the per-particle functors.
#pragma once
#include <cstdint>

#include "neighbors/grid.hpp"
#include "particles/kinds.hpp"

namespace mps {

struct ParticleView {
  NeighborView nb;            // positions, cell keys and cell ranges
  const Vec3* vel;
  const real* pressure;
  const real* pnd;            // number density at the current positions
  const real* conc;           // Wendland concentration within re_c (only when re_c > 0)
  const std::uint8_t* kind;
  const std::uint8_t* surface;
};

MPS_HD_INLINE bool in_solve(std::uint8_t kind) { return kind == FLUID || kind == WALL; }
MPS_HD_INLINE bool is_unknown(std::uint8_t kind, std::uint8_t surface) { return in_solve(kind) && !surface; }

}  // namespace mps
