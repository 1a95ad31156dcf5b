"""Pre-flight checks of a validated case, before any particle is generated.

    from mpsflow.sanity import check_case
    estimate = check_case(case, out_dir="runs/tank")   # raises CaseError, else returns estimates

case.py checks each key on its own; this module checks what only the whole case
shows: particle count, memory, output size, the geometry's consistency and the
time stepping. Counts come from the boxes and l0 with the lattice rules of
geometry.py (per axis, no particle arrays); removal of fluid near walls and of
overlaps is ignored, so the estimates are upper bounds.

Environment: MPSFLOW_MAX_PARTICLES caps the estimated particle count, MPSFLOW_MAX_CELLS the
neighbour-grid cells (default: the core's limit, 2e9); memory is compared with MemAvailable.
"""
from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

from .case import CaseError, _fmt
from .geometry import dummy_layers_needed, influence_radii

PARTICLE_BYTES = 271      # solver state per particle (with the CPU cell scan's float positions and the PPE row maps)
NEIGHBOUR_BYTES = 9.6     # PPE matrix entry (float value + int column, 20 % reserve) per Laplacian neighbour
LIST_BYTES = 13.0         # per particle and candidate within re + skin: two int slot arrays (candidates, exact
                          # neighbours), each 1.25x the largest count (about 1.3x the mean), for every particle
GENERATION_BYTES = 96     # numpy temporaries per lattice point while geometry.build runs
MAX_STEPS = 10**8
MIN_TOLERANCE = 1e-15     # a relative residual double precision can still reach
CORE_MAX_CELLS = 2.0e9    # the core refuses larger neighbour grids
SNAPSHOT_FIELD_BYTES = {"velocity": 32, "pressure": 8, "number_density": 8, "kind": 4, "surface": 4, "id": 4}
_TINY = 1e-6              # in units of l0, as in geometry.py


def _prod(xs) -> float:
    """Product that stays 0 when a factor is 0 (never 0 * inf = nan)."""
    xs = [float(x) for x in xs]
    return 0.0 if any(x == 0 for x in xs) else math.prod(xs)


def _ceil(x: float) -> float:
    return math.ceil(x) if math.isfinite(x) and abs(x) < 1e18 else x


def _solid_n(lo: float, hi: float, l0: float) -> float:
    """Lattice points of geometry._solid_axis from lo up to (not including) the face hi."""
    x = (hi - lo) / l0 - 0.5 + _TINY
    return math.floor(x) + 1 if math.isfinite(x) and abs(x) < 1e18 else x


def _env_number(name: str, source: str) -> float | None:
    try:
        return float(os.environ[name]) if os.environ.get(name) else None
    except ValueError:
        raise CaseError(f"{source}: environment variable {name}={os.environ[name]!r} must be a number") from None


def available_memory() -> int:
    """MemAvailable from /proc/meminfo, else free physical pages (bytes)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 2**62  # unknown: do not refuse


def estimate(raw: dict) -> dict:
    """Particles by kind, neighbour-grid cells, memory and output bytes of a case (its raw dict)."""
    dim, l0, m = raw["case"]["dimension"], raw["particles"]["spacing"], raw["mps"]
    radii = influence_radii(m, l0)
    layers = m["dummy_layers"] or dummy_layers_needed(l0, *radii)
    fluid = sum(_prod(max(1, _ceil((hi - lo) / l0 - _TINY)) for lo, hi in zip(b["min"], b["max"]))
                for b in raw["fluid_block"])
    wall = dummy = biggest_solid = 0.0
    for c in raw["container"]:  # per axis: coordinates with layer <= k (geometry.container)
        axes = []
        for a, (lo, hi) in enumerate(zip(c["min"], c["max"])):
            n = _solid_n(lo, hi, l0)
            opened = sum(f"{s}{'xyz'[a]}" in c["open"] for s in "-+")
            axes.append([n - 1] + [n + 1 + 2 * k - opened * (k + 1) for k in (0, layers)])
        inside, walls, total = (_prod(ax[j] for ax in axes) for j in range(3))
        wall, dummy = wall + walls - inside, dummy + total - walls
        biggest_solid = max(biggest_solid, _prod(ax[0] + 2 + 2 * layers for ax in axes))
    for o in raw["obstacle"]:  # wall layer on the surface, `layers` dummy layers inside
        n = [_solid_n(lo, hi, l0) + 1 for lo, hi in zip(o["min"], o["max"])]
        core = [_prod(max(0, k - 2 * d) for k in n) for d in (1, layers + 1)]
        wall, dummy = wall + _prod(n) - core[0], dummy + core[0] - core[1]
        biggest_solid = max(biggest_solid, _prod(n))
    count = fluid + wall + dummy
    # neighbour grid as model.domain_for / grid_for build it
    re_max, boxes = max(radii), raw["fluid_block"] + raw["obstacle"]
    boxes = boxes + [{"min": [x - layers * l0 for x in c["min"]], "max": [x + layers * l0 for x in c["max"]]}
                     for c in raw["container"]]
    lo = [min(b["min"][a] for b in boxes) - 2 * re_max for a in range(dim)]
    hi = [max(b["max"][a] for b in boxes) + 2 * re_max for a in range(dim)]
    hi[-1] += hi[-1] - lo[-1]
    lo, hi = raw["domain"]["min"] or lo, raw["domain"]["max"] or hi
    cell = re_max + m["neighbor_skin"] * l0
    cells = _prod(max(1, _ceil((b - a) / cell)) for a, b in zip(lo, hi))
    # memory: solver state + PPE matrix + cell tables (a histogram per thread), or the generation peak
    r = re_max / l0
    ball = (lambda q: math.pi * q * q - 1) if dim == 2 else (lambda q: 4 / 3 * math.pi * q**3 - 1)
    neighbours, candidates = ball(m["re_laplacian"]), ball(r + m["neighbor_skin"])
    solver = (count * (PARTICLE_BYTES + 64 + neighbours * NEIGHBOUR_BYTES) + count * candidates * LIST_BYTES
              + cells * 4 * (2 + (os.cpu_count() or 1)))
    memory = max(solver, GENERATION_BYTES * (biggest_solid + fluid))
    # output: snapshots (uncompressed VTU) and the probe/gauge CSV rows
    t, out = raw["time"], raw["output"]
    n_snap = 1 - _ceil(-t["end"] / t["output_interval"] - 1e-9) if out["snapshots"] else 0  # floor + 1
    per_particle = 41 + sum(SNAPSHOT_FIELD_BYTES[f] for f in out["fields"])
    snap_bytes = n_snap * (count * per_particle + 4096)
    columns = [len(raw[s]) for s in ("probe", "gauge") if raw[s]]
    rows = t["end"] / (out["probe_interval"] or t["dt"]) + 2
    csv_bytes = sum(rows * 16 * (1 + c) for c in columns)
    as_int = lambda x: int(x) if math.isfinite(x) else math.inf  # noqa: E731  (nan from inf - inf, too)
    return {"particles": {"fluid": as_int(fluid), "wall": as_int(wall), "dummy": as_int(dummy),
                          "total": as_int(count)},
            "dummy_layers": layers, "grid_cells": as_int(cells), "domain": {"min": lo, "max": hi},
            "memory_bytes": as_int(memory), "snapshots": n_snap, "snapshot_bytes": as_int(snap_bytes),
            "csv_bytes": as_int(csv_bytes), "output_bytes": as_int(snap_bytes + csv_bytes),
            "steps": as_int(_ceil(t["end"] / t["dt"] - 1e-9))}


def _size(b: float) -> str:
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if b >= scale:
            return f"{b / scale:.3g} {unit}" if b < 2**60 else f"{b:.3g} bytes"
    return f"{b:.0f} bytes"


def check_case(case, out_dir=None) -> dict:
    """Refuse (CaseError naming file, key, value and what is allowed) a case that cannot run
    here: too many steps, intervals shorter than dt, core integer overflows, fluid outside its
    container / [domain] or buried in an obstacle, probes and gauges outside, too many particles
    or grid cells, too little memory, too little disk in `out_dir` (if given).
    Returns estimate(case.raw) plus the available memory (and free disk) it was compared with."""
    raw, src = case.raw, str(case.source)
    dim, l0, t, out = raw["case"]["dimension"], raw["particles"]["spacing"], raw["time"], raw["output"]

    def fail(key, msg):
        raise CaseError(f"{src}: {key}: {msg}")

    # ---- time stepping (the integer keys that reach the core are bounded in the schema)
    if t["end"] / t["dt"] > MAX_STEPS:
        fail("time.dt", f"dt = {t['dt']!r} needs {t['end'] / t['dt']:.3g} steps to end = {t['end']!r}; "
             f"allowed at most {MAX_STEPS:.0e} steps (dt >= {t['end'] / MAX_STEPS:g})")
    for key, v, unused in (("time.output_interval", t["output_interval"], "output.snapshots = false"),
                           ("output.probe_interval", out["probe_interval"], "unset: every step")):
        if v is not None and v < t["dt"] * (1 - 1e-9) and (out["snapshots"] or key != "time.output_interval"):
            default = " (the default, end / 20)" if key == "time.output_interval" and v == t["end"] / 20 else ""
            fail(key, f"{v!r}{default} is shorter than time.dt = {t['dt']!r}; allowed: >= dt (or {unused})")
    sv = raw["solver"]
    if sv["tolerance"] < MIN_TOLERANCE:
        fail("solver.tolerance", f"{sv['tolerance']!r} cannot be reached in double precision "
             f"(the solve would always run max_iterations); allowed: >= {MIN_TOLERANCE:g}")

    # ---- geometry: room in the containers, fluid in a container (if any), in [domain], not in an obstacle
    tol, d = _TINY * l0, raw["domain"]
    for i, c in enumerate(raw["container"]):
        ext = [hi - lo for lo, hi in zip(c["min"], c["max"])]
        if min(ext) < 4 * l0 - tol:
            fail(f"container[{i}].max", f"{_fmt(c['max'])} leaves extents {_fmt([round(e, 12) for e in ext])}: "
                 f"too small for spacing {l0!r} (wall, fluid and wall need room); allowed: every extent "
                 f">= 4*l0 = {4 * l0:g}")
    for i, b in enumerate(raw["fluid_block"]):
        for a in range(dim):
            if (d["min"] and b["min"][a] < d["min"][a]) or (d["max"] and b["max"][a] > d["max"][a] + tol):
                key = "min" if d["min"] and b["min"][a] < d["min"][a] else "max"
                fail(f"fluid_block[{i}].{key}", f"block {_fmt(b['min'])}..{_fmt(b['max'])} reaches outside "
                     f"[domain] (particles there are removed at once); allowed: inside domain.min = "
                     f"{_fmt(d['min'])}, domain.max = {_fmt(d['max'])}")
        if raw["container"] and not any(all(b["min"][a] >= c["min"][a] + 0.5 * l0 - tol
                                            and b["max"][a] <= c["max"][a] + tol for a in range(dim))
                                        for c in raw["container"]):
            c = raw["container"][0]
            key = "min" if any(b["min"][a] < c["min"][a] + 0.5 * l0 - tol for a in range(dim)) else "max"
            fail(f"fluid_block[{i}].{key}", f"block {_fmt(b['min'])}..{_fmt(b['max'])} is not inside any "
                 f"container; allowed for container[0]: min >= {_fmt([x + 0.5 * l0 for x in c['min']])} "
                 f"(half a spacing inside the wall) and max <= {_fmt(c['max'])} on every axis "
                 "(open faces do not extend the box)")
        for j, o in enumerate(raw["obstacle"]):
            if all(b["min"][a] > o["min"][a] - 0.5 * l0 and b["max"][a] <= o["max"][a] + 0.5 * l0 + tol
                   for a in range(dim)):
                fail(f"fluid_block[{i}].min", f"block {_fmt(b['min'])}..{_fmt(b['max'])} lies entirely "
                     f"inside obstacle[{j}] {_fmt(o['min'])}..{_fmt(o['max'])}, so it holds no fluid")
    est = estimate(raw)
    re_max = max(influence_radii(raw["mps"], l0))
    geo = raw["container"] + raw["obstacle"] + raw["fluid_block"]
    lo = d["min"] or [min(b["min"][a] for b in geo) - 2 * re_max for a in range(dim)]
    hi = d["max"] or [max(b["max"][a] for b in geo) + 2 * re_max for a in range(dim)]
    for i, p in enumerate(raw["probe"]):
        if not all(lo[a] <= p["position"][a] <= hi[a] for a in range(dim)):
            where = "[domain]" if d["min"] or d["max"] else "the geometry's box expanded by 2*re"
            fail(f"probe[{i}].position", f"{_fmt(p['position'])} ({p['name']!r}) lies outside the domain; "
                 f"allowed: {_fmt(lo)} <= position <= {_fmt(hi)} ({where})")
    for i, g in enumerate(raw["gauge"]):
        x = g["position"]
        if raw["container"] and not any(all(c["min"][a] - tol <= x[a] <= c["max"][a] + tol for a in range(dim - 1))
                                        for c in raw["container"]):
            c = raw["container"][0]
            fail(f"gauge[{i}].position", f"{_fmt(x)} ({g['name']!r}) is outside every container's horizontal "
                 f"extent; allowed for container[0]: {_fmt(c['min'][:-1])} <= position <= {_fmt(c['max'][:-1])}")

    # ---- particle count, neighbour grid and memory
    n, cells, mem = est["particles"], est["grid_cells"], est["memory_bytes"]
    cap, cell_cap = _env_number("MPSFLOW_MAX_PARTICLES", src), _env_number("MPSFLOW_MAX_CELLS", src)
    avail = est["available_memory"] = available_memory()
    kinds = f"fluid {n['fluid']:.4g}, wall {n['wall']:.4g}, dummy {n['dummy']:.4g}"
    key, setting = "particles.spacing", f"spacing {l0!r}"
    if raw["mps"]["dummy_layers"] and n["dummy"] > n["fluid"] + n["wall"]:
        key, setting = "mps.dummy_layers", f"dummy_layers = {raw['mps']['dummy_layers']}"
    if cap is not None and n["total"] > cap:
        fail(key, f"{setting} gives an estimated {n['total']:.4g} particles ({kinds}); allowed: at "
             f"most MPSFLOW_MAX_PARTICLES = {cap:g} (a larger spacing or a smaller geometry)")
    cell_limit = min(CORE_MAX_CELLS, cell_cap or math.inf)
    if cells > cell_limit:
        what = "[domain]" if d["min"] or d["max"] else "the geometry"
        fail(("domain.max" if d["max"] else "domain.min") if what == "[domain]" else key,
             f"{what} spans {_fmt(est['domain']['min'])}..{_fmt(est['domain']['max'])}: with {setting} "
             f"the neighbour grid has {cells:.4g} cells; allowed: at most {cell_limit:.4g}"
             + (" (MPSFLOW_MAX_CELLS)" if cell_cap and cell_cap < CORE_MAX_CELLS else ""))
    if mem > avail:
        fail(key, f"{setting} gives an estimated {n['total']:.4g} particles ({kinds}) and "
             f"{cells:.4g} grid cells needing about {_size(mem)} of memory; available: {_size(avail)}")

    # ---- output size against the free disk space of the result folder
    if out_dir is not None:
        folder = Path(out_dir).absolute()
        while not folder.exists() and folder != folder.parent:
            folder = folder.parent
        try:
            free = est["free_disk_bytes"] = shutil.disk_usage(folder).free
        except OSError:
            free = math.inf  # cannot tell: do not refuse
        if est["output_bytes"] > free:
            snap = est["snapshot_bytes"] >= est["csv_bytes"]
            k = "time.output_interval" if snap else "output.probe_interval"
            v = t["output_interval"] if snap else out["probe_interval"]
            fail(k, f"{'unset (a row every step)' if v is None else _fmt(v)} gives about {_size(est['output_bytes'])} of output "
                 f"({est['snapshots']} snapshots of {n['total']:.4g} particles, probe and gauge rows); "
                 f"free in {folder}: {_size(free)} (a longer interval, fewer output.fields, or "
                 "output.snapshots = false)")
    return est
