"""From a validated case to a running solver: parameters, particles, grid."""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from . import _core
from .geometry import ParticleSet, build, dummy_layers_needed, influence_radii

GRADIENT_FORMS = {"symmetric": 0, "koshizuka": 1}
PRECONDITIONERS = {"jacobi": 0, "block_sgs": 1, "polynomial": 2, "multigrid": 3}  # cpp/solver/preconditioner.hpp


def vertical_axis(dim: int) -> int:
    return dim - 1


def params_from_case(raw: dict) -> "_core.Params":
    dim = raw["case"]["dimension"]
    l0 = raw["particles"]["spacing"]
    mps, fl, sv = raw["mps"], raw["fluid"], raw["solver"]
    p = _core.Params()
    p.dim = dim
    p.l0 = l0
    p.density = fl["density"]
    p.viscosity = fl["viscosity"]
    g = list(fl["gravity"]) + [0.0] * (3 - dim)
    p.gravity = tuple(g)
    p.re_n, p.re_lap, p.re_c = influence_radii(mps, l0)
    p.gamma = mps["gamma"]
    p.beta_low = mps["surface_beta_low"]
    p.beta_high = mps["surface_beta_high"]
    p.alpha = mps["surface_alpha"]
    p.gradient = GRADIENT_FORMS[mps["gradient"]]
    p.clip_negative_pressure = mps["clip_negative_pressure"]
    g_layer = math.hypot(*fl["gravity"]) or 9.81  # the cap's unit ρ|g| l0 needs a g without gravity
    p.pressure_cap = mps["gradient_cap"] * fl["density"] * g_layer * l0
    p.shifting = mps["shifting"]
    p.compressibility = mps["compressibility"]
    p.collision_distance = mps["collision_distance"] * l0
    p.collision_distance_solid = mps["collision_distance_wall"] * l0
    p.restitution = mps["collision_restitution"]
    p.solver_tolerance = sv["tolerance"]
    p.solver_max_iterations = sv["max_iterations"]
    p.preconditioner = PRECONDITIONERS[sv["preconditioner"]]
    p.preconditioner_block = sv["preconditioner_block"]
    p.preconditioner_degree = sv["preconditioner_degree"]
    p.skin = mps["neighbor_skin"] * l0
    return p


@dataclass
class Domain:
    lo: np.ndarray  # (3,)
    hi: np.ndarray


def domain_for(raw: dict, particles: ParticleSet, re_max: float) -> Domain:
    """The case's [domain], else the particles' bounding box with a margin of
    2 re (and room above for splashes: one more height of the geometry)."""
    dim = raw["case"]["dimension"]
    d = raw.get("domain", {}) or {}
    lo = particles.pos.min(axis=0) - 2 * re_max
    hi = particles.pos.max(axis=0) + 2 * re_max
    v = vertical_axis(dim)
    hi[v] += hi[v] - lo[v]
    if d.get("min") is not None:
        lo[:dim] = d["min"]
    if d.get("max") is not None:
        hi[:dim] = d["max"]
    if dim == 2:
        lo[2], hi[2] = -1.0, 1.0
    return Domain(lo, hi)


def grid_for(domain: Domain, cell: float, dim: int) -> "_core.Grid":
    ext = domain.hi - domain.lo
    n = [max(1, math.ceil(e / cell)) for e in ext]
    if dim == 2:
        n[2] = 1
    return _core.Grid(tuple(domain.lo), cell, n[0], n[1], n[2], dim)


@dataclass
class Model:
    """Everything needed to start (or restart) the solver for a case."""
    raw: dict
    params: "_core.Params"
    particles: ParticleSet
    domain: Domain
    grid: "_core.Grid"
    layers: int
    lattice: dict

    @property
    def dim(self) -> int:
        return self.raw["case"]["dimension"]

    @property
    def spacing(self) -> float:
        return self.raw["particles"]["spacing"]


def build_model(raw: dict) -> Model:
    params = params_from_case(raw)
    l0 = params.l0
    radii = params.re_n, params.re_lap, params.re_c
    layers = raw["mps"].get("dummy_layers") or dummy_layers_needed(l0, *radii)
    particles = build(raw, l0, layers)
    re_max = max(radii)
    domain = domain_for(raw, particles, re_max)
    grid = grid_for(domain, re_max + params.skin, raw["case"]["dimension"])
    lattice = _core.lattice_constants(params.dim, l0, *radii)
    return Model(raw, params, particles, domain, grid, layers, lattice)


def make_solver(model: Model, backend: str = "cpu", threads: int = 0, state: dict | None = None):
    """A solver at the initial state of the model, or at `state` (a checkpoint)."""
    t = model.raw["time"]
    n = len(model.particles.kind)
    if state is None:
        state = {
            "pos": model.particles.pos,
            "vel": np.zeros((n, 3)),
            "pressure": np.zeros(n),
            "kind": model.particles.kind,
            "id": np.arange(n, dtype=np.int32),
        }
    courant = t.get("courant") or 0.0
    return _core.make_solver(backend, model.params, model.grid,
                             np.ascontiguousarray(state["pos"], dtype=np.float64),
                             np.ascontiguousarray(state["vel"], dtype=np.float64),
                             np.ascontiguousarray(state["pressure"], dtype=np.float64),
                             np.ascontiguousarray(state["kind"], dtype=np.uint8),
                             np.ascontiguousarray(state["id"], dtype=np.int32),
                             t["dt"], courant, t["isolated_courant"], threads)


def solver_at_checkpoint(model: Model, backend: str, threads: int, arrays: dict, meta: dict):
    """A solver at a checkpoint's particles and clock. Particles marked removed in the
    checkpoint are dropped again on loading, so their count is added to the saved one."""
    s = make_solver(model, backend, threads, state=arrays)
    s.set_clock(meta["time"], meta["step"], meta["removed"] + s.info()["removed"])
    return s
