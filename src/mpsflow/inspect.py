"""A dry run: validate a case, build its particles and report them, without stepping."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .geometry import DUMMY, FLUID, WALL
from .model import Model, build_model, make_solver
from .sanity import estimate

def inspect_case(raw: dict, threads: int = 0) -> tuple[dict, Model]:
    model = build_model(raw)
    solver = make_solver(model, "cpu", threads)
    p = model.params
    counts = model.particles.counts()
    n = sum(counts.values())
    stats = {}
    radii = {"number_density": p.re_n, "laplacian": p.re_lap, "concentration": p.re_c}
    for label, re in radii.items():
        if not re:  # no concentration: the paper's number density in the source term
            continue
        lo, mean, hi = solver.neighbor_stats(re)
        stats[label] = {"radius": re, "min": lo, "mean": mean, "max": hi}
    report = {
        "case": raw["case"]["name"],
        "dimension": model.dim,
        "spacing": model.spacing,
        "particles": {**counts, "total": n},
        "dummy_layers": model.layers,
        "lattice": model.lattice,
        "neighbors": stats,
        "domain": {"min": model.domain.lo[:model.dim].tolist(), "max": model.domain.hi[:model.dim].tolist()},
        "grid": {"cell": model.grid.h, "cells": int(model.grid.num_cells)},
        "memory_bytes": estimate(raw)["memory_bytes"],
        "steps": int(np.ceil(raw["time"]["end"] / raw["time"]["dt"] - 1e-9)),
    }
    return report, model


def format_report(r: dict) -> str:
    c = r["particles"]
    lines = [
        f"case {r['case']} ({r['dimension']}D), spacing l0 = {r['spacing']:g} m",
        f"particles: {c['fluid']:,} fluid, {c['wall']:,} wall, {c['dummy']:,} dummy ({r['dummy_layers']} layers), "
        f"{c['total']:,} in all",
        "ideal lattice: n0 = {n0_n:.6g} (number density), n0 = {n0_lap:.6g} (Laplacian), "
        "lambda0 = {lambda0:.6g} m^2, |F0| = {f0:.6g}".format(**r["lattice"]),
    ]
    for label, s in r["neighbors"].items():
        lines.append(f"neighbours within {s['radius']:.4g} m ({label}): min {s['min']}, mean {s['mean']:.1f}, "
                     f"max {s['max']} (fluid and wall particles)")
    lines += [
        f"domain {r['domain']['min']} .. {r['domain']['max']} m, {r['grid']['cells']:,} cells of {r['grid']['cell']:.4g} m",
        f"memory estimate: {r['memory_bytes'] / 2**20:,.1f} MiB; {r['steps']:,} steps at the maximum dt",
    ]
    return "\n".join(lines)


def draw_geometry(model: Model, path: Path, max_points: int = 200_000) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pos, kind = model.particles.pos, model.particles.kind
    rng = np.random.default_rng(0)
    if len(pos) > max_points:  # a picture needs no more points than it has pixels
        keep = rng.choice(len(pos), max_points, replace=False)
        pos, kind = pos[keep], kind[keep]
    views = [(0, 1, "x [m]", "y [m]")] if model.dim == 2 else [(0, 1, "x [m]", "y [m]"), (0, 2, "x [m]", "z [m]")]
    fig, axes = plt.subplots(1, len(views), figsize=(6.5 * len(views), 5.5), squeeze=False)
    style = {FLUID: ("tab:blue", "fluid"), WALL: ("black", "wall"), DUMMY: ("0.7", "dummy")}
    for ax, (a, b, la, lb) in zip(axes[0], views):
        for k in (DUMMY, WALL, FLUID):
            m = kind == k
            ax.scatter(pos[m, a], pos[m, b], s=1.5, c=style[k][0], label=f"{style[k][1]} ({np.count_nonzero(m):,})",
                       linewidths=0)
        ax.set_aspect("equal")
        ax.set_xlabel(la)
        ax.set_ylabel(lb)
    axes[0][0].legend(loc="upper right", markerscale=6, fontsize=8)
    fig.suptitle(f"{model.raw['case']['name']}: initial particles, l0 = {model.spacing:g} m"
                 + (" (plan and side projections)" if model.dim == 3 else ""))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
