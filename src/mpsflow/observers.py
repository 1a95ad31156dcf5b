"""What a run records besides snapshots: pressure probes and water-level gauges.

- Probe pressure: the kernel-weighted average of the pressures of the fluid and
  wall particles within r_e (the number-density radius) of the probe point,
  sum W(r) P / sum W(r), with the MPS weight W; 0 when no particle is that near.
- Gauge level: the particle number density (all kinds) is sampled on the gauge's
  vertical line every l0/4 from its bottom upwards; the level is the first height
  where it falls below half of n0 (a flat free surface has about half a
  neighbourhood), interpolated linearly between samples. A dry bottom gives the
  bottom itself. Splashes above the first drop are ignored.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

LEVEL_THRESHOLD = 0.5


def _vec3(p, dim):
    v = list(p) + [0.0] * (3 - len(p))
    return v if dim == 3 else v[:2] + [0.0]


class CsvSeries:
    """A CSV file with a time column, flushed after every row (a crash loses nothing)."""

    def __init__(self, path: Path, names: list[str], append: bool = False):
        self.file = open(path, "a" if append else "w", newline="")
        self.writer = csv.writer(self.file)
        if not append:
            self.writer.writerow(["time"] + names)
            self.file.flush()

    @staticmethod
    def truncate_after(path: Path, time: float) -> None:
        """Drop the rows later than `time` (written after a checkpoint, before a crash)."""
        if not Path(path).exists():
            return
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        keep = [rows[0]] + [r for r in rows[1:] if r and float(r[0]) <= time * (1 + 1e-12) + 1e-15]
        with open(path, "w", newline="") as f:
            csv.writer(f).writerows(keep)

    def write(self, time: float, values) -> None:
        self.writer.writerow([f"{time:.9g}"] + [f"{v:.9g}" for v in values])
        self.file.flush()

    def close(self) -> None:
        self.file.close()


class Probes:
    def __init__(self, raw: dict):
        dim = raw["case"]["dimension"]
        self.names = [p["name"] for p in raw.get("probe", [])]
        self.points = np.array([_vec3(p["position"], dim) for p in raw.get("probe", [])], dtype=np.float64).reshape(-1, 3)

    def sample(self, solver) -> np.ndarray:
        return solver.sample_pressure(self.points) if len(self.points) else np.zeros(0)


class Gauges:
    def __init__(self, raw: dict, bottom_default: float, top_default: float, spacing: float):
        dim = raw["case"]["dimension"]
        v = dim - 1
        self.names, lines, self.heights = [], [], []
        for g in raw.get("gauge", []):
            lo = g.get("bottom") if g.get("bottom") is not None else bottom_default
            hi = g.get("top") if g.get("top") is not None else top_default
            z = np.arange(lo, hi + 1e-12, spacing / 4)
            pts = np.zeros((len(z), 3))
            pts[:, :v] = g["position"]
            pts[:, v] = z
            self.names.append(g["name"])
            lines.append(pts)
            self.heights.append(z)
        self.sizes = [len(z) for z in self.heights]
        self.points = np.concatenate(lines) if lines else np.zeros((0, 3))

    def sample(self, solver) -> np.ndarray:
        if not self.names:
            return np.zeros(0)
        dens = np.split(solver.sample_density(self.points), np.cumsum(self.sizes)[:-1])
        return np.array([level(z, d) for z, d in zip(self.heights, dens)])


def level(z: np.ndarray, density: np.ndarray) -> float:
    """First height (from the bottom) where density drops below the threshold."""
    below = np.flatnonzero(density < LEVEL_THRESHOLD)
    if len(below) == 0:
        return float(z[-1])
    k = below[0]
    if k == 0:
        return float(z[0])
    d0, d1 = density[k - 1], density[k]
    return float(z[k - 1] + (d0 - LEVEL_THRESHOLD) / (d0 - d1) * (z[k] - z[k - 1]))
