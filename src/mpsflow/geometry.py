"""Particles from boxes: fluid blocks, containers (wall + dummy layers) and obstacles.

Conventions (docs/case-format.md):
- A fluid block [min, max) takes the lattice points min + k*l0 with min <= p < max,
  so a block [l0, l0 + a) holds ceil(a/l0) particles per axis.
- A container's wall particles sit on its inner faces; dummy layers lie behind them.
  Water touching a wall therefore starts one spacing l0 inside it.
- Solid faces are moved to the nearest point of the global lattice k*l0 (by at
  most l0/2), so that all solids share one lattice.
- An obstacle is a solid box: wall particles on its surface, dummy layers inside.
- Containers join: the solids of one container inside another's interior (or in
  the wall thickness beyond another's open face) are removed, so an L-shaped
  channel is two containers, and a channel open towards a reservoir cuts its
  opening into the reservoir's wall.
All generation is vectorised numpy; nothing loops over particles in Python.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from scipy.spatial import cKDTree

FLUID, WALL, DUMMY = 0, 1, 2
KIND_NAMES = {FLUID: "fluid", WALL: "wall", DUMMY: "dummy"}
_EPS = 1e-6  # in units of l0


@dataclass
class ParticleSet:
    pos: np.ndarray   # (n, 3) float64, z = 0 in 2D
    kind: np.ndarray  # (n,) uint8

    def counts(self) -> dict:
        return {name: int(np.count_nonzero(self.kind == k)) for k, name in KIND_NAMES.items()}


def source_radius(mps: dict, l0: float) -> float:
    """Support of the pressure source's concentration; 0 with the paper's number density."""
    return mps["re_concentration"] * l0 if mps["source_density"] == "concentration" else 0.0


def influence_radii(mps: dict, l0: float) -> tuple[float, float, float]:
    """(re_n, re_lap, re_c) of a case's [mps] table, in metres."""
    return mps["re_number_density"] * l0, mps["re_laplacian"] * l0, source_radius(mps, l0)


def dummy_layers_needed(l0: float, re_n: float, re_lap: float, re_c: float = 0.0) -> int:
    """Layers behind a wall so that wall particles have a full number-density and
    concentration neighbourhood (depth max(re_n, re_c)) and fluid one spacing off
    the wall a full Laplacian and concentration neighbourhood (depth
    max(re_lap, re_c) - l0)."""
    need_wall = math.floor(max(re_n, re_c) / l0 + _EPS)
    need_fluid = math.ceil(max(re_lap, re_c) / l0 - _EPS) - 2
    return max(1, need_wall, need_fluid)


def _half_open_axis(lo: float, hi: float, l0: float) -> np.ndarray:
    n = max(0, math.ceil((hi - lo) / l0 - _EPS))
    return lo + l0 * np.arange(n)


def _lattice(axes: list[np.ndarray]) -> np.ndarray:
    grids = np.meshgrid(*axes, indexing="ij")
    pts = np.stack([g.ravel() for g in grids], axis=1)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    return pts


def fluid_block(lo, hi, l0: float) -> np.ndarray:
    return _lattice([_half_open_axis(a, b, l0) for a, b in zip(lo, hi)])


def snap(x, l0: float) -> np.ndarray:
    """Solid faces lie on the global lattice k*l0: a face is moved to the nearest
    lattice point (by at most l0/2), so that the solids of all boxes share one
    lattice and no two solid particles are closer than l0."""
    return np.rint(np.asarray(x, float) / l0) * l0


def _solid_axis(lo: float, hi: float, l0: float, layers: int, outward: bool) -> np.ndarray:
    """Coordinates of one axis of a solid (faces already on the lattice): the
    lattice from lo to hi, and `layers` extra layers beyond both faces when they
    grow outward (containers)."""
    k0, k1 = int(round(lo / l0)), int(round(hi / l0))
    if outward:
        k0, k1 = k0 - layers, k1 + layers
    return l0 * np.arange(k0, k1 + 1)


def _steps_outside(c: np.ndarray, lo: float, hi: float, l0: float) -> np.ndarray:
    """Per coordinate: -1 strictly inside (lo, hi), 0 on a face, k for k layers beyond."""
    tol = _EPS * l0
    out = np.full(c.shape, -1, dtype=np.int64)
    below, above = c < lo + tol, c > hi - tol
    out[below] = np.rint((lo - c[below]) / l0).astype(np.int64)
    out[above] = np.rint((c[above] - hi) / l0).astype(np.int64)
    return out


def container(lo, hi, open_faces, l0: float, layers: int) -> tuple[np.ndarray, np.ndarray]:
    dim = len(lo)
    lo, hi = snap(lo, l0), snap(hi, l0)
    pts = _lattice([_solid_axis(a, b, l0, layers, outward=True) for a, b in zip(lo, hi)])
    steps = np.stack([_steps_outside(pts[:, a], lo[a], hi[a], l0) for a in range(dim)], axis=1)
    layer = steps.max(axis=1)
    keep = layer >= 0
    tol = _EPS * l0
    for face in open_faces:
        a = "xyz".index(face[1])
        if face[0] == "+":
            keep &= pts[:, a] < hi[a] - tol
        else:
            keep &= pts[:, a] > lo[a] + tol
    pts, layer = pts[keep], layer[keep]
    return pts, np.where(layer == 0, WALL, DUMMY).astype(np.uint8)


def obstacle(lo, hi, l0: float, layers: int) -> tuple[np.ndarray, np.ndarray]:
    dim = len(lo)
    lo, hi = snap(lo, l0), snap(hi, l0)
    pts = _lattice([_solid_axis(a, b, l0, layers, outward=False) for a, b in zip(lo, hi)])
    depth = np.stack([np.minimum(pts[:, a] - lo[a], hi[a] - pts[:, a]) for a in range(dim)], axis=1)
    layer = np.rint(depth.min(axis=1) / l0).astype(np.int64)
    keep = layer <= layers
    return pts[keep], np.where(layer[keep] == 0, WALL, DUMMY).astype(np.uint8)


def _dedupe_solids(pts: np.ndarray, kind: np.ndarray, l0: float):
    """Where solids of two boxes coincide keep one particle, a wall one if any."""
    order = np.argsort(kind, kind="stable")  # walls first
    pts, kind = pts[order], kind[order]
    tree = cKDTree(pts)
    pairs = tree.query_pairs(0.25 * l0, output_type="ndarray")
    drop = np.zeros(len(pts), bool)
    if len(pairs):
        drop[np.maximum(pairs[:, 0], pairs[:, 1])] = True  # keep the first (wall) of each pair
    return pts[~drop], kind[~drop]


def _carve_region(c: dict, l0: float, layers: int) -> tuple[np.ndarray, np.ndarray]:
    """The open interior of a container, extended through its open faces by the
    wall thickness: solids of other containers there are removed, which joins
    containers into one vessel (a channel through an opening of a reservoir)."""
    lo, hi = snap(c["min"], l0), snap(c["max"], l0)
    tol, reach = _EPS * l0, (layers + 1) * l0
    lo_out, hi_out = lo + tol, hi - tol
    for face in c.get("open", []):
        a = "xyz".index(face[1])
        if face[0] == "+":
            hi_out[a] = hi[a] + reach
        else:
            lo_out[a] = lo[a] - reach
    return lo_out, hi_out


def _containers(raw: dict, l0: float, layers: int) -> tuple[list, list]:
    boxes = raw.get("container", [])
    parts = [container(c["min"], c["max"], c.get("open", []), l0, layers) for c in boxes]
    regions = [_carve_region(c, l0, layers) for c in boxes]
    solids, kinds = [], []
    for i, (p, k) in enumerate(parts):
        keep = np.ones(len(p), bool)
        for j, (lo, hi) in enumerate(regions):
            if j != i:
                d = len(lo)
                keep &= ~np.all((p[:, :d] > lo) & (p[:, :d] < hi), axis=1)
        solids.append(p[keep])
        kinds.append(k[keep])
    return solids, kinds


def build(raw: dict, l0: float, layers: int) -> ParticleSet:
    """All particles of a case (its merged raw dict), fluid first."""
    solids, skinds = _containers(raw, l0, layers)
    for o in raw.get("obstacle", []):
        p, k = obstacle(o["min"], o["max"], l0, layers)
        solids.append(p)
        skinds.append(k)
    spts = np.concatenate(solids) if solids else np.zeros((0, 3))
    skind = np.concatenate(skinds) if skinds else np.zeros(0, np.uint8)
    if len(spts):
        spts, skind = _dedupe_solids(spts, skind, l0)

    fluid = np.concatenate([fluid_block(b["min"], b["max"], l0) for b in raw.get("fluid_block", [])] or [np.zeros((0, 3))])
    if len(fluid) > 1:  # overlapping blocks: one particle per lattice site
        _, first = np.unique(np.rint(fluid / (0.25 * l0)).astype(np.int64), axis=0, return_index=True)
        fluid = fluid[np.sort(first)]
    for o in raw.get("obstacle", []):  # the core of a thick obstacle is hollow: drop fluid there too
        inside = np.all((fluid[:, :len(o["min"])] > np.asarray(o["min"]) - 0.5 * l0)
                        & (fluid[:, :len(o["max"])] < np.asarray(o["max"]) + 0.5 * l0), axis=1)
        fluid = fluid[~inside]
    if len(spts) and len(fluid):
        # Fluid inside or too close to a solid is dropped: it would overlap the wall layer.
        near = cKDTree(spts).query(fluid, distance_upper_bound=0.75 * l0)[0]
        fluid = fluid[~np.isfinite(near)]
    pos = np.concatenate([fluid, spts])
    kind = np.concatenate([np.full(len(fluid), FLUID, np.uint8), skind])
    order = np.argsort(kind, kind="stable")
    return ParticleSet(np.ascontiguousarray(pos[order]), np.ascontiguousarray(kind[order]))
