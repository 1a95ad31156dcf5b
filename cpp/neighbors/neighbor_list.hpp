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

// Fills particle i's slot: visit(put) calls put(j, r) for each neighbour to
// keep; near ones (r < near_radius) go to the front, far ones to the back.
template <class Visit>
MPS_HD_INLINE void fill_slot(int i, long capacity, real near_radius, int* near_end, int* far_begin, int* index,
                             Visit&& visit) {
  long a = long(i) * capacity, b = a + capacity;
  visit([&](int j, real r) { index[r < near_radius ? a++ : --b] = j; });
  near_end[i] = int(a);
  far_begin[i] = int(b);
}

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
    int c = 0;
    fill_slot(i, capacity, near_radius, near_end, far_begin, index, [&](auto&& put) {
      if (has_neighbor_list(kind[i]))
        for_each_cell_neighbor(cells, i, far_radius, [&](int j, Vec3, real r) {
          if (++c <= capacity) put(j, r);
        });
    });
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
    fill_slot(i, capacity, near_radius, near_end, far_begin, index, [&](auto&& put) {
      for_each_neighbor(candidates, i, far_radius, [&](int j, Vec3, real r) { put(j, r); });
    });
  }
};

}  // namespace mps
