"""Particle snapshots as binary VTU files (one per output time) collected by a
PVD series file, which ParaView opens as a time series."""
from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np

from .files import atomic_write_text


def write_vtu(path: Path, points: np.ndarray, fields: dict[str, np.ndarray]) -> None:
    n = len(points)
    cells = [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))]
    tmp = Path(path).with_name(f".{Path(path).name}.tmp.vtu")
    meshio.write(tmp, meshio.Mesh(points, cells, point_data=fields), file_format="vtu",
                 binary=True, compression="zlib")
    tmp.replace(path)


class PvdSeries:
    """The index of all snapshots; rewritten (atomically) after each one."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.entries: list[tuple[float, str]] = []

    def add(self, time: float, vtu: Path) -> None:
        self.entries.append((time, Path(vtu).relative_to(self.path.parent).as_posix()))
        rows = "\n".join(f'    <DataSet timestep="{t:.9g}" part="0" file={quoteattr(f)}/>' for t, f in self.entries)
        atomic_write_text(self.path, '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                          f"  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n")
