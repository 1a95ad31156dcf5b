"""The time loop of one case with its observers: snapshots, probes, gauges, summary."""
from __future__ import annotations

import math
import os
import platform
import shutil
import time as wallclock
from pathlib import Path

import numpy as np

from . import _core
from .case import Case, load_case
from .geometry import FLUID, KIND_NAMES
from .io.files import atomic_write_json
from .io.vtk import PvdSeries, write_vtu
from .model import Model, build_model, make_solver, vertical_axis
from .observers import CsvSeries, Gauges, Probes


class RunError(Exception):
    """A run that cannot start or had to stop (a user-facing message)."""


def choose_backend(name: str) -> str:
    reason = _core.cuda_unavailable_reason()
    if name == "auto":
        return "cpu" if reason else "cuda"
    if name == "cuda" and reason:
        raise RunError(f"--backend cuda: no usable GPU ({reason})")
    if name not in ("cpu", "cuda"):
        raise RunError(f"--backend {name!r}: allowed values are cpu, cuda, auto")
    return name


def prepare_out_dir(out: Path, overwrite: bool) -> None:
    if out.exists() and any(out.iterdir()):
        if not overwrite:
            raise RunError(f"{out} is not empty: choose another --out, or pass --overwrite to replace it")
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)


class Simulation:
    """A case, its solver and its result folder. `run()` steps to the end time."""

    def __init__(self, case: Case, out: Path, backend: str = "cpu", threads: int = 0,
                 overwrite: bool = False, progress: bool = True):
        self.case, self.raw, self.out = case, case.raw, Path(out)
        self.backend = choose_backend(backend)
        self.threads = threads or os.cpu_count() or 1
        self.progress = progress
        prepare_out_dir(self.out, overwrite)
        self.model: Model = build_model(self.raw)
        self.solver = make_solver(self.model, self.backend, self.threads)
        atomic_write_json(self.out / "case.json", self.raw)
        if case.source and Path(case.source).is_file():
            shutil.copyfile(case.source, self.out / "case.toml")
        self._setup_observers()
        self.status = "running"
        self.wall_seconds = 0.0
        self.ppe_max = 0
        self.started = wallclock.strftime("%Y-%m-%dT%H:%M:%S%z")

    def _setup_observers(self) -> None:
        t, o = self.raw["time"], self.raw["output"]
        self.dt = t["dt"]
        self.end = t["end"]
        self.output_interval = t["output_interval"] or self.end / 20
        self.probe_interval = o.get("probe_interval") or 0.0
        v = vertical_axis(self.model.dim)
        pos, kind = self.model.particles.pos, self.model.particles.kind
        fluid_bottom = pos[kind == FLUID, v].min() if np.any(kind == FLUID) else pos[:, v].min()
        self.probes = Probes(self.raw)
        self.gauges = Gauges(self.raw, fluid_bottom, self.model.domain.hi[v], self.model.spacing)
        self.probe_csv = CsvSeries(self.out / "probes.csv", self.probes.names) if self.probes.names else None
        self.gauge_csv = CsvSeries(self.out / "gauges.csv", self.gauges.names) if self.gauges.names else None
        self.snapshots = o["snapshots"]
        self.fields = o["fields"]
        if self.snapshots:
            (self.out / "snapshots").mkdir(exist_ok=True)
            self.pvd = PvdSeries(self.out / f"{self.raw['case']['name']}.pvd")
        self.n_snap = 0
        self.next_snapshot = 0.0
        self.next_probe = 0.0

    # ---- observers ----
    def record(self, t: float, force: bool = False) -> None:
        eps = 1e-9 * self.dt
        if force or t >= self.next_probe - eps:
            if self.probe_csv:
                self.probe_csv.write(t, self.probes.sample(self.solver))
            if self.gauge_csv:
                self.gauge_csv.write(t, self.gauges.sample(self.solver))
            self.next_probe = t + self.probe_interval if self.probe_interval else t
        if self.snapshots and (force or t >= self.next_snapshot - eps):
            self.write_snapshot(t)
            self.next_snapshot += self.output_interval
            while self.next_snapshot <= t + eps:
                self.next_snapshot += self.output_interval

    def write_snapshot(self, t: float) -> None:
        s = self.solver
        order = np.argsort(s.ids())
        pos = s.positions()[order]
        available = {
            "velocity": lambda: s.velocities()[order],
            "pressure": lambda: s.pressures()[order],
            "number_density": lambda: s.number_densities()[order] / self.model.lattice["n0_n"],
            "kind": lambda: s.kinds()[order].astype(np.int32),
            "surface": lambda: s.surface_flags()[order].astype(np.int32),
            "id": lambda: s.ids()[order],
        }
        fields = {name: available[name]() for name in self.fields}
        if "velocity" in fields:
            fields["speed"] = np.linalg.norm(fields["velocity"], axis=1)
        path = self.out / "snapshots" / f"{self.raw['case']['name']}_{self.n_snap:06d}.vtu"
        write_vtu(path, pos, fields)
        self.pvd.add(t, path)
        self.n_snap += 1
        self.write_summary()

    # ---- the loop ----
    def run(self) -> dict:
        t0 = wallclock.perf_counter()
        info = self.solver.info()
        self.record(info["time"], force=True)
        bar = self._progress_bar()
        self._last_bar = 0.0
        try:
            while info["time"] < self.end - 1e-9 * self.dt:
                info = self.solver.step()
                self.ppe_max = max(self.ppe_max, info["ppe_iterations"])
                self.record(info["time"])
                if bar:
                    self._update_bar(bar, info, t0)
                if not info["ppe_converged"]:
                    raise RunError(f"pressure solve did not converge at step {info['step']} "
                                   f"(t = {info['time']:.6g} s, residual {info['ppe_residual']:.3g})")
            self.status = "completed"
        except (RunError, RuntimeError) as e:
            self.status = f"failed: {e}"
            raise RunError(str(e)) from e
        finally:
            if bar:
                bar.close()
            self.wall_seconds = wallclock.perf_counter() - t0
            if self.status == "completed" and self.snapshots and self.solver.info()["time"] > self.pvd.entries[-1][0] + 1e-12:
                self.write_snapshot(self.solver.info()["time"])
            for f in (self.probe_csv, self.gauge_csv):
                if f:
                    f.close()
            self.write_summary()
        return self.summary()

    def _progress_bar(self):
        if not self.progress:
            return None
        from tqdm import tqdm
        return tqdm(total=self.end, unit="s", unit_scale=False, desc=self.raw["case"]["name"], mininterval=1.0,
                    bar_format="{desc}: {percentage:3.0f}%|{bar}| t={n:.3f}/{total:.3f} s [{elapsed}<{remaining}{postfix}]")

    def _update_bar(self, bar, info, t0) -> None:
        now = wallclock.perf_counter()
        if now - self._last_bar < 1.0 and info["time"] < self.end - 1e-9 * self.dt:
            return  # a terminal line a second is enough
        self._last_bar = now
        bar.n = min(info["time"], self.end)
        bar.set_postfix_str(f"{info['step'] / (now - t0):.1f} steps/s, PPE {info['ppe_iterations']} it, "
                            f"C={info['courant']:.2f}", refresh=False)
        bar.refresh()

    # ---- summary ----
    def summary(self) -> dict:
        info = self.solver.info()
        counts = self.model.particles.counts()
        stages = self.solver.stage_seconds()
        steps = max(info["step"], 1)
        return {
            "case": self.raw["case"]["name"],
            "status": self.status,
            "backend": self.solver.backend,
            "threads": self.threads if self.backend == "cpu" else None,
            "started": self.started,
            "machine": {"host": platform.node(), "cpu_count": os.cpu_count(), "platform": platform.platform()},
            "particles": {"initial": counts, "active": info["active"], "removed": info["removed"],
                          "fluid_now": self._fluid_now()},
            "spacing": self.model.spacing,
            "lattice": self.model.lattice,
            "dummy_layers": self.model.layers,
            "steps": info["step"],
            "simulated_time": info["time"],
            "last_dt": info["dt"],
            "last_courant": info["courant"],
            "wall_seconds": self.wall_seconds,
            "stage_seconds": stages,
            "seconds_per_step": self.wall_seconds / steps,
            "ppe_iterations": {"total": self.solver.ppe_iterations_total(),
                               "mean": self.solver.ppe_iterations_total() / steps, "max": self.ppe_max,
                               "last_residual": info["ppe_residual"]},
            "snapshots": self.n_snap,
        }

    def _fluid_now(self) -> int:
        return int(np.count_nonzero(self.solver.kinds() == FLUID))

    def write_summary(self) -> None:
        atomic_write_json(self.out / "summary.json", self.summary())


def run(case, out, overrides=(), backend: str = "cpu", threads: int = 0, overwrite: bool = False,
        progress: bool = False) -> dict:
    """Python API: run a case (a path or a loaded Case) into the folder `out`; returns the summary."""
    if not isinstance(case, Case):
        case = load_case(case, overrides)
    return Simulation(case, Path(out), backend, threads, overwrite, progress).run()
