// Particle kinds. Fluid moves; wall particles take part in the pressure solve;
// dummy particles only complete the number density behind walls; removed ones
// (left the domain) are sorted to the end of the arrays and dropped.
#pragma once
#include <cstdint>

namespace mps {
enum Kind : std::uint8_t { FLUID = 0, WALL = 1, DUMMY = 2, REMOVED = 3 };
}
