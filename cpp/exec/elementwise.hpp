// Element-wise functors and reduction operators that every part of the core uses.
#pragma once
#include "exec/hd.hpp"

namespace mps {

template <class T>
struct CopyArray {
  const T* src;
  T* dst;
  MPS_HD void operator()(int i) const { dst[i] = src[i]; }
};

struct Max {
  template <class T>
  MPS_HD T operator()(T a, T b) const { return a > b ? a : b; }
};

}  // namespace mps
