// Building the neighbour list of NeighborList (grid.hpp) from the binned cells:
// one cell scan per particle, after which every stage loops over about
// 4/3 pi (re + skin)^3 candidates instead of the 27 cells' (3 h)^3. Each
// particle fills a slot of fixed capacity in the one scan; when a slot
// overflows, the build is redone with a larger capacity (rare: the capacity
// keeps a margin over the largest count seen).
#pragma once
#include "neighbors/grid.hpp"
#include "particles/kinds.hpp"

namespace mps {

MPS_HD_INLINE bool has_neighbor_list(std::uint8_t kind) { return kind == FLUID || kind == WALL; }

// Fills i's slot: near candidates from the front, far ones from the back, each
// in cell-scan order; count[i] = all candidates (> capacity: overflowed).
struct NeighborListFill {
  NeighborView cells;  // without a list
  const std::uint8_t* kind;
  real near_radius, far_radius;
  long capacity;
  int* near_end;
  int* far_begin;
  int* index;
  int* count;
  MPS_HD void operator()(int i) const {
    const long slot = long(i) * capacity;
    long a = slot, b = slot + capacity;
    int c = 0;
    if (has_neighbor_list(kind[i]))
      for_each_cell_neighbor(cells, i, far_radius, [&](int j, Vec3, real r) {
        if (++c > capacity) return;
        index[r < near_radius ? a++ : --b] = j;
      });
    near_end[i] = int(a);
    far_begin[i] = int(b);
    count[i] = c;
  }
};

// The same slot layout from a list of candidates, keeping those now within the
// radii (the exact neighbours, for stages at fixed positions).
struct NeighborListFilter {
  NeighborView candidates;
  real near_radius, far_radius;
  long capacity;
  int* near_end;
  int* far_begin;
  int* index;
  MPS_HD void operator()(int i) const {
    const long slot = long(i) * capacity;
    long a = slot, b = slot + capacity;
    for_each_neighbor(candidates, i, far_radius, [&](int j, Vec3, real r) { index[r < near_radius ? a++ : --b] = j; });
    near_end[i] = int(a);
    far_begin[i] = int(b);
  }
};

}  // namespace mps
