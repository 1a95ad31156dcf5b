// A 3-component vector; 2D runs keep z = 0.
#pragma once
#include "exec/hd.hpp"
#include <cmath>

namespace mps {

struct Vec3 {
  real x, y, z;
};

MPS_HD_INLINE Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
MPS_HD_INLINE Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
MPS_HD_INLINE Vec3 operator*(real s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
MPS_HD_INLINE Vec3& operator+=(Vec3& a, Vec3 b) { a.x += b.x; a.y += b.y; a.z += b.z; return a; }
MPS_HD_INLINE real dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
MPS_HD_INLINE real norm2(Vec3 a) { return dot(a, a); }
MPS_HD_INLINE real norm(Vec3 a) { return sqrt(norm2(a)); }

}  // namespace mps
