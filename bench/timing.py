"""Timing of the solver on a shipped case: seconds per step, particle-steps per
second, the per-stage split and PPE iterations, for each backend/thread count.

    python bench/timing.py --case dambreak3d --steps 50 --threads 1,2
    python bench/timing.py --case dambreak3d --set particles.spacing=0.0085 --backend cuda --steps 100

Output is off; the first steps (`--warmup`) are not timed. Prints a table and,
with --json FILE, writes the numbers.
"""
from __future__ import annotations

import argparse
import json
import platform
import time

from mpsflow.case import load_case
from mpsflow.cli import case_path
from mpsflow.model import build_model, make_solver

STAGES = ("neighbor_search", "viscosity_gravity", "collision", "number_density", "free_surface",
          "ppe_assembly", "ppe_solve", "pressure_gradient")


def measure(model, backend: str, threads: int, steps: int, warmup: int) -> dict:
    s = make_solver(model, backend, threads)
    s.step(warmup)
    before, it0 = dict(s.stage_seconds()), s.ppe_iterations_total()
    t0 = time.perf_counter()
    info = s.step(steps)
    wall = time.perf_counter() - t0
    after = s.stage_seconds()
    n = int(info["active"])
    return {"backend": backend, "threads": threads, "particles": n, "steps": steps, "dt": info["dt"],
            "seconds_per_step": wall / steps, "seconds_per_1000_steps": 1000 * wall / steps,
            "particle_steps_per_second": n * steps / wall,
            "ppe_iterations_per_step": (s.ppe_iterations_total() - it0) / steps,
            "stages": {k: (after.get(k, 0) - before.get(k, 0)) / steps for k in STAGES}}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default="dambreak3d")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--backend", default="cpu", choices=["cpu", "cuda"])
    ap.add_argument("--threads", default="0", help="comma-separated CPU thread counts (0 = all cores)")
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    case = load_case(case_path(a.case), a.overrides)
    model = build_model(case.raw)
    counts = model.particles.counts()
    print(f"{a.case}: l0 = {model.spacing} m, {counts['fluid']:,} fluid + {counts['wall']:,} wall + "
          f"{counts['dummy']:,} dummy particles; {platform.node()}, {time.strftime('%Y-%m-%d')}")
    rows = [measure(model, a.backend, int(t), a.steps, a.warmup) for t in a.threads.split(",")]
    head = f"{'backend':8s} {'thr':>3s} {'s/step':>8s} {'s/1000 st':>9s} {'Mpart-st/s':>10s} {'PPE it':>6s}  " + \
           " ".join(f"{k[:10]:>10s}" for k in STAGES)
    print(head)
    for r in rows:
        print(f"{r['backend']:8s} {r['threads']:3d} {r['seconds_per_step']:8.4f} {r['seconds_per_1000_steps']:9.1f} "
              f"{r['particle_steps_per_second'] / 1e6:10.3f} {r['ppe_iterations_per_step']:6.1f}  "
              + " ".join(f"{100 * r['stages'][k] / r['seconds_per_step']:9.1f}%" for k in STAGES))
    if len(rows) > 1:
        print(f"speed-up {rows[0]['threads']} -> {rows[-1]['threads']} threads: "
              f"{rows[0]['seconds_per_step'] / rows[-1]['seconds_per_step']:.2f}x")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"case": a.case, "overrides": a.overrides, "counts": counts, "runs": rows}, f, indent=2)


if __name__ == "__main__":
    main()
