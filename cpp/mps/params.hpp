// The validated case, as the step needs it: one small struct, absolute units.
#pragma once
#include "particles/vec.hpp"
#include "solver/preconditioner.hpp"

namespace mps {

enum GradientForm : int { GRADIENT_SYMMETRIC = 0, GRADIENT_KOSHIZUKA = 1 };

struct Params {
  int dim = 2;
  real l0 = 0.01;
  real density = 1000.0;
  real viscosity = 1.01e-6;  // kinematic
  Vec3 gravity{0.0, -9.81, 0.0};
  real re_n = 0.021;    // number density, gradient, divergence, free surface
  real re_lap = 0.031;  // Laplacian (viscosity, pressure Poisson equation)
  real re_c = 0;        // support of the PND source's Wendland concentration (0: the paper's number density)
  real gamma = 0.01;    // weight of the PND term in the mixed PPE source
  real beta_low = 0.80, beta_high = 0.97, alpha = 0.9;  // free-surface rule
  int gradient = GRADIENT_SYMMETRIC;
  bool clip_negative_pressure = true;
  real pressure_cap = INFINITY;  // symmetric form: background B_i = max(0, Pmin_i - cap), Pa
  real compressibility = 0.45e-9;  // 1/Pa; keeps the PPE regular for enclosed clusters
  real collision_distance = 0.005;        // fluid-fluid
  real collision_distance_solid = 0.008;  // fluid-wall/dummy
  real restitution = 0.2;
  real solver_tolerance = 1e-8;
  int solver_max_iterations = 2000;
  PreconditionerChoice preconditioner;
  real shifting = 0.0;  // particle shifting coefficient A (0: off)
  real skin = 0.0;  // extra cell size beyond re; re-bin when 2 * max displacement > skin
  // Computed once from the ideal lattice (see lattice.hpp).
  real n0_n = 0, n0_lap = 0, lambda0 = 0, f0 = 0;
  real c0 = 0;         // Wendland lattice sum within re_n (shifting)
  real c0_source = 0;  // Wendland lattice sum within re_c (PND source)
};

// The largest radius any stage searches: the neighbour grid's cells and lists cover it.
inline real largest_radius(const Params& p) { return fmax(fmax(p.re_n, p.re_lap), p.re_c); }

}  // namespace mps
