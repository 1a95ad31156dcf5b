// Observers evaluated at arbitrary points (probes, gauges) and neighbour counts.
#pragma once
#include "mps/fields.hpp"
#include "mps/kernel.hpp"

namespace mps {

// Pressure probe: kernel-weighted average of fluid and wall particle pressures
// within re of the point, sum W P / sum W; 0 where no such particle is near.
struct SamplePressure {
  ParticleView v;
  real re;
  const Vec3* x;
  real* out;
  MPS_HD void operator()(int k) const {
    real sw = 0, swp = 0;
    for_each_near_point(v.nb, x[k], re, [&](int j, Vec3, real r) {
      if (!in_solve(v.kind[j])) return;
      const real w = weight(r, re);
      sw += w;
      swp += w * v.pressure[j];
    });
    out[k] = sw > 0 ? swp / sw : 0;
  }
};

// Number density of all particles at a point, relative to n0 (1 inside the
// fluid or a wall, about 0.5 on a flat free surface, 0 in air).
struct SampleDensity {
  NeighborView nb;
  real re, n0;
  const Vec3* x;
  real* out;
  MPS_HD void operator()(int k) const {
    real s = 0;
    for_each_near_point(nb, x[k], re, [&](int, Vec3, real r) { s += weight(r, re); });
    out[k] = s / n0;
  }
};

struct CountNeighbors {
  NeighborView nb;
  const std::uint8_t* kind;
  real re;
  int* count;
  MPS_HD void operator()(int i) const {
    int c = 0;
    if (in_solve(kind[i])) for_each_neighbor(nb, i, re, [&](int, Vec3, real) { ++c; });
    count[i] = c;
  }
};

}  // namespace mps
