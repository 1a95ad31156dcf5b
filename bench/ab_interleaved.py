"""Two builds of mpsflow timed in turn on the same case, for A/B comparisons on a shared
machine whose speed drifts within minutes by more than a code change moves it
(docs/performance.md: the same run took 195 s and 228 s an hour apart).

    python bench/ab_interleaved.py --a /tmp/old/src --b src --until 1.0 --every 10 --threads 2

Each build runs in its own process (PYTHONPATH = its source folder, the built module
copied into it), from the same case and initial state. The two take turns of
`--every` steps until each has reached `--until` simulated seconds (or timed
`--steps` steps), the other waiting meanwhile, so that a drift of the machine falls
on both alike. Prints, per build, the steps, seconds per step, PPE iterations and
milliseconds per stage, with the ratio B / A, and the spread of that ratio over the
pairs of neighbouring stretches. Only the solver's Python API is used, so that older
builds can be compared.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

# Runs in each build's process: make the solver, then time `N` steps per line read.
WORKER = r"""
import json, sys, time
from mpsflow.case import load_case
from mpsflow.cli import case_path
from mpsflow.model import build_model, make_solver
case, threads, overrides = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3])
s = make_solver(build_model(load_case(case_path(case), overrides).raw), "cpu", threads)
print(json.dumps({"particles": int(s.info()["active"])}), flush=True)
for line in sys.stdin:
    before, it0, t0, n0 = dict(s.stage_seconds()), s.ppe_iterations_total(), s.info()["time"], s.info()["step"]
    start = time.perf_counter()
    s.step(int(line))
    wall = time.perf_counter() - start
    info, after = s.info(), s.stage_seconds()
    print(json.dumps({"wall": wall, "steps": info["step"] - n0, "simulated": info["time"] - t0,
                      "time": info["time"], "iterations": s.ppe_iterations_total() - it0,
                      "stages": {k: v - before.get(k, 0) for k, v in after.items()}}), flush=True)
"""


class Build:
    def __init__(self, label: str, src: str, case: str, threads: int, overrides: list[str]):
        env = dict(os.environ, PYTHONPATH=src, OMP_NUM_THREADS=str(threads), OPENBLAS_NUM_THREADS="1")
        self.label, self.src = label, src
        self.proc = subprocess.Popen([sys.executable, "-c", WORKER, case, str(threads), json.dumps(overrides)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
        self.particles = self.read()["particles"]
        self.stretches: list[dict] = []
        self.time = 0.0

    def read(self) -> dict:
        line = self.proc.stdout.readline()
        if not line:
            raise SystemExit(f"build {self.label} ({self.src}): its worker stopped")
        return json.loads(line)

    def run(self, steps: int) -> None:
        self.proc.stdin.write(f"{steps}\n")
        self.proc.stdin.flush()
        self.stretches.append(self.read())
        self.time = self.stretches[-1]["time"]

    def total(self, key: str) -> float:
        return sum(s[key] for s in self.stretches)

    def stage_ms(self) -> dict:
        names = self.stretches[0]["stages"]
        return {k: 1e3 * sum(s["stages"][k] for s in self.stretches) / self.total("steps") for k in names}

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def report(a: Build, b: Build, every: int) -> str:
    rows = [("steps", a.total("steps"), b.total("steps")),
            ("s/step", a.total("wall") / a.total("steps"), b.total("wall") / b.total("steps")),
            ("wall s per simulated s", a.total("wall") / a.total("simulated"), b.total("wall") / b.total("simulated")),
            ("PPE iterations per step", a.total("iterations") / a.total("steps"),
             b.total("iterations") / b.total("steps"))]
    sa, sb = a.stage_ms(), b.stage_ms()
    rows += [(f"{k} (ms per step)", sa[k], sb.get(k, 0.0)) for k in sa]
    out = [f"| | A: {a.src} | B: {b.src} | B / A |", "|---|---|---|---|"]
    out += [f"| {name} | {x:.4g} | {y:.4g} | {y / x if x else float('nan'):.3f} |" for name, x, y in rows]
    ratios = sorted((q["wall"] / q["steps"]) / (p["wall"] / p["steps"]) for p, q in zip(a.stretches, b.stretches))
    pick = lambda f: ratios[min(len(ratios) - 1, int(f * len(ratios)))]
    out.append(f"\nB / A in s/step over {len(ratios)} pairs of stretches of {every} steps: median {pick(0.5):.3f}, "
               f"10-90 % {pick(0.1):.3f}-{pick(0.9):.3f}")
    return "\n".join(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--a", required=True, help="source folder of build A (with its built _core module)")
    p.add_argument("--b", required=True, help="source folder of build B")
    p.add_argument("--case", default="dambreak3d")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--every", type=int, default=10, help="steps per turn (default 10)")
    p.add_argument("--until", type=float, help="simulated seconds for each build")
    p.add_argument("--steps", type=int, help="instead of --until: timed steps for each build")
    a = p.parse_args()
    if (a.until is None) == (a.steps is None) or a.every < 1:
        p.error("give one of --until and --steps, and --every >= 1")
    builds = [Build("A", a.a, a.case, a.threads, a.overrides), Build("B", a.b, a.case, a.threads, a.overrides)]
    print(f"{a.case}, {builds[0].particles:,} particles, {a.threads} threads, turns of {a.every} steps, "
          f"{time.strftime('%Y-%m-%d %H:%M')}", flush=True)

    def left(b: Build) -> int:  # steps of b's next turn, 0 when done
        if a.steps is None:
            return a.every if b.time < a.until - 1e-12 else 0
        return min(a.every, a.steps - int(b.total("steps")))

    while any(left(b) for b in builds):
        for b in builds:
            if left(b):
                b.run(left(b))
    for b in builds:
        b.close()
    print(report(*builds, a.every))


if __name__ == "__main__":
    main()
