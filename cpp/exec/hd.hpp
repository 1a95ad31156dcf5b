// MPS_HD marks a function usable on host and device: the physics is written once.
#pragma once
#ifdef __CUDACC__
#define MPS_HD __host__ __device__
#define MPS_HD_INLINE __host__ __device__ __forceinline__
#else
#define MPS_HD
#define MPS_HD_INLINE inline
#endif

namespace mps {
// One place decides the floating-point type of the physics.
using real = double;
}
