// Building the neighbour list of NeighborList (grid.hpp) from the binned cells:
// one cell scan per particle, after which every stage loops over about
// 4/3 pi (re + skin)^3 candidates instead of the 27 cells' (3 h)^3.
#pragma once
#include "neighbors/grid.hpp"
#include "particles/kinds.hpp"

namespace mps {

MPS_HD_INLINE bool has_neighbor_list(std::uint8_t kind) { return kind == FLUID || kind == WALL; }

// count[i] = number of candidates of i within far radius; near[i] those within near radius.
struct NeighborListCount {
  NeighborView cells;  // without a list
  const std::uint8_t* kind;
  real near_radius, far_radius;
  int* count;
  int* near;
  MPS_HD void operator()(int i) const {
    int c = 0, m = 0;
    if (has_neighbor_list(kind[i]))
      for_each_cell_neighbor(cells, i, far_radius, [&](int, Vec3, real r) {
        ++c;
        if (r < near_radius) ++m;
      });
    count[i] = c;
    near[i] = m;
  }
};

// Fills the list, near candidates first, each part in cell-scan order.
// On entry near_end[i] holds the near count; on exit the end of the near part.
struct NeighborListFill {
  NeighborView cells;
  const std::uint8_t* kind;
  real near_radius, far_radius;
  const int* begin;
  int* near_end;
  int* index;
  MPS_HD void operator()(int i) const {
    int a = begin[i], b = begin[i] + near_end[i];
    near_end[i] = b;
    if (has_neighbor_list(kind[i]))
      for_each_cell_neighbor(cells, i, far_radius, [&](int j, Vec3, real r) { index[r < near_radius ? a++ : b++] = j; });
  }
};

}  // namespace mps
