"""Time-step study of the 3D dam break (`dambreak3d`, l0 = 0.02 m, first simulated
second): the same case at several Courant numbers, each a `mpsflow run` folder
(resumable; a completed one is not run again), compared with the run at the
smallest Courant number. Runs that differ from a reference only by a 1 % change
of γ measure the chaotic scatter between runs that should agree, so that a
time-step effect can be told from it.

    python bench/timestep_study.py --out runs/timestep --threads 2

Per run: steps, wall time, PPE iterations; the surge front (99.9th percentile of
the fluid's x) at 0.2, 0.3 and 0.4 s; the arrival of the water at the box's
pressure probe (its 20 ms running mean above 500 Pa) and the largest 20 ms mean;
the RMS differences from the reference of the 20 ms means of the box pressure
(up to 0.5 s, the impact, and after it) and of the two gauges. Prints a Markdown table for docs/validation.md, writes it
to OUT/timestep.md and OUT/timestep.csv, and the figure OUT/timestep.png.
"""
from __future__ import annotations

import argparse
import datetime
import json
import platform
from pathlib import Path

import numpy as np

from mpsflow.post.results import nearest_snapshot, read_fluid, read_series, running_mean, write_table
from mpsflow.studies import run_or_resume

CASE = "dambreak3d"
# label: overrides. Δt_max = 0.05 l0 s/m (1 ms) up to Courant 0.2, the default 0.075 l0 at 0.3, 0.1 l0 at 0.4.
# "one limit": the isolated particles (spray) under the same Courant number as the others, as
# before time.isolated_courant existed; the default gives them 0.5.
RUNS = {
    "C0.1": ["time.courant=0.1", "time.dt=0.001", "output.probe_interval=0.001", "time.isolated_courant=0.1"],
    "C0.2": ["time.courant=0.2", "time.dt=0.001", "output.probe_interval=0.001", "time.isolated_courant=0.2"],
    "C0.2, γ 0.0099": ["time.courant=0.2", "time.dt=0.001", "output.probe_interval=0.001", "mps.gamma=0.0099",
                       "time.isolated_courant=0.2"],
    "C0.3, one limit": ["time.isolated_courant=0.3"],
    "C0.3, γ 0.0099, one limit": ["mps.gamma=0.0099", "time.isolated_courant=0.3"],
    "C0.3 (default)": [],
    "C0.4": ["time.courant=0.4", "time.dt=0.002", "output.probe_interval=0.002", "time.isolated_courant=0.4"],
}
FRONT_TIMES = (0.2, 0.3, 0.4)  # s: before the water reaches the box
WINDOW = 0.02                  # s: running mean of the probes (the impact's step-to-step noise)
ARRIVAL = 500.0                # Pa
IMPACT_END = 0.5               # s: the box pressure compared up to and after it


def folder(out: Path, label: str) -> Path:
    return out / label.replace(" (default)", "").replace(", ", "_").replace(" ", "").replace("γ", "gamma")


def smoothed(run: Path, table: str, column: str, clock: np.ndarray) -> np.ndarray:
    t, cols = read_series(run / table)
    return np.interp(clock, t, running_mean(t, cols[column], WINDOW))


def measure(run: Path, ref: Path) -> dict:
    s = json.loads((run / "summary.json").read_text())
    clock, _ = read_series(ref / "probes.csv")
    front = [float(np.percentile(read_fluid(p, t).pos[:, 0], 99.9))
             for t, p in (nearest_snapshot(run, x, 0.005) for x in FRONT_TIMES)]
    box = smoothed(run, "probes.csv", "box_front_low", clock)
    def rms(table, col, when=slice(None)):
        d = smoothed(run, table, col, clock) - smoothed(ref, table, col, clock)
        return float(np.sqrt(np.mean(d[when] ** 2)))
    impact = clock < IMPACT_END  # the impact's rise and peak, then the flow along the box
    return dict(steps=s["steps"], wall_s=s["wall_seconds"], ppe_it=s["ppe_iterations"]["mean"],
                front=front, arrival=float(clock[np.argmax(box > ARRIVAL)]), peak=float(box.max()),
                peak_t=float(clock[box.argmax()]), box_rms=rms("probes.csv", "box_front_low", impact),
                box_rms_after=rms("probes.csv", "box_front_low", ~impact),
                h_column_rms=rms("gauges.csv", "h_column"), h_box_rms=rms("gauges.csv", "h_front_of_box"))


def figure(out: Path, runs: dict[str, Path]) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for label, run in runs.items():
        t, p = read_series(run / "probes.csv")
        tg, g = read_series(run / "gauges.csv")
        style = "--" if "γ" in label else "-"
        a.plot(t, running_mean(t, p["box_front_low"], WINDOW) / 1000, style, lw=1, label=label)
        b.plot(tg, running_mean(tg, g["h_front_of_box"], WINDOW), style, lw=1, label=label)
    a.set_ylabel("box front pressure, z = 0.02 m [kPa]\n(20 ms running mean)")
    b.set_ylabel("water height 0.1 m before the box [m]")
    b.set_xlabel("t [s]")
    a.legend(fontsize=8, ncol=2)
    a.set_title(f"{CASE}, l0 = 0.02 m: the time step (Courant number C, Δt_max); mpsflow, no experiment",
                fontsize=9)
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path = out / "timestep.png"
    fig.savefig(path, dpi=110)
    return path


def main(argv=None) -> int:
    from mpsflow.cli import case_path
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="folder: one run folder per setting")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--backend", default="cpu", choices=["cpu", "cuda", "auto"])
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    runs = {label: folder(out, label) for label in RUNS}
    for label, o in RUNS.items():
        print(f"timestep study: {label} -> {runs[label]}", flush=True)
        run_or_resume(runs[label], case_path(CASE), o, a.backend, a.threads, False, "timestep study",
                      "python bench/timestep_study.py")
    ref = runs["C0.1"]
    m = {label: measure(run, ref) for label, run in runs.items()}
    names = ["run", "steps", "wall_s", "ppe_it", *(f"front_x_m_t{t:g}" for t in FRONT_TIMES), "arrival_s",
             "peak_pa", "peak_t_s", "box_rms_to_0.5s_pa", "box_rms_after_0.5s_pa", "h_column_rms_m",
             "h_front_of_box_rms_m"]
    write_table(out / "timestep.csv", names,
                [(k, v["steps"], v["wall_s"], v["ppe_it"], *v["front"], v["arrival"], v["peak"], v["peak_t"],
                  v["box_rms"], v["box_rms_after"], v["h_column_rms"], v["h_box_rms"]) for k, v in m.items()])
    md = [f"{CASE}, first second, backend {a.backend}, {a.threads or 'all'} threads, {platform.node()}, "
          f"{datetime.date.today()}; differences from the C0.1 run:", "",
          "| run | steps | wall s | PPE it/step | front x at 0.2 / 0.3 / 0.4 s [m] | box: arrival [s] | "
          "largest 20 ms mean [kPa] (at [s]) | RMS difference of the box pressure, t < 0.5 s / after [Pa] | "
          "RMS differences of the gauges h_column / h_front_of_box [mm] |", "|---|---|---|---|---|---|---|---|---|"]
    md += [f"| {k} | {v['steps']:,} | {v['wall_s']:.0f} | {v['ppe_it']:.1f} | "
           f"{' / '.join(f'{x:.3f}' for x in v['front'])} | {v['arrival']:.3f} | {v['peak'] / 1000:.2f} "
           f"({v['peak_t']:.3f}) | {v['box_rms']:.0f} / {v['box_rms_after']:.0f} | "
           f"{1000 * v['h_column_rms']:.1f} / {1000 * v['h_box_rms']:.1f} |"
           for k, v in m.items()]
    (out / "timestep.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    print(f"figure: {figure(out, runs)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
