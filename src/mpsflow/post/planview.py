"""Plan views of the free surface: on a horizontal grid, the topmost fluid
particle of each cell (its height and velocity), and the vessel's walls in plan."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .centreline import SPRAY_DENSITY


@dataclass
class TopSurface:
    x_edges: np.ndarray
    y_edges: np.ndarray
    z: np.ndarray    # (nx, ny) height of the topmost particle centre, NaN where dry
    vel: np.ndarray  # (nx, ny, 3) its velocity, NaN where dry

    @property
    def speed(self) -> np.ndarray:
        return np.linalg.norm(self.vel, axis=2)


def top_surface(pos: np.ndarray, vel: np.ndarray, density: np.ndarray, x_edges: np.ndarray,
                y_edges: np.ndarray, min_density: float = SPRAY_DENSITY) -> TopSurface:
    """For each cell of the grid (x_edges x y_edges), the topmost fluid particle that is not spray."""
    keep = density >= min_density
    pos, vel = pos[keep], vel[keep]
    ix = np.searchsorted(x_edges, pos[:, 0], side="right") - 1
    iy = np.searchsorted(y_edges, pos[:, 1], side="right") - 1
    nx, ny = len(x_edges) - 1, len(y_edges) - 1
    inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
    cell = ix[inside] * ny + iy[inside]
    z, v = pos[inside, 2], vel[inside]
    order = np.lexsort((-z, cell))                    # by cell, highest first
    first = order[np.r_[True, np.diff(cell[order]) != 0]] if len(order) else order
    zt = np.full(nx * ny, np.nan)
    vt = np.full((nx * ny, 3), np.nan)
    zt[cell[first]], vt[cell[first]] = z[first], v[first]
    return TopSurface(x_edges, y_edges, zt.reshape(nx, ny), vt.reshape(nx, ny, 3))


def vessel_mask(boxes, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """True at the grid points (x[i], y[j]) inside the plan of any box ((min, max) pairs)."""
    X, Y = np.meshgrid(x, y, indexing="ij")
    m = np.zeros(X.shape, bool)
    for lo, hi in boxes:
        m |= (X >= lo[0]) & (X <= hi[0]) & (Y >= lo[1]) & (Y <= hi[1])
    return m


def draw_walls(ax, boxes, xlim, ylim, resolution: float = 0.005) -> None:
    """The outline of the union of the boxes in plan: the vessel's walls (black)."""
    x = np.arange(xlim[0] - resolution, xlim[1] + 2 * resolution, resolution)
    y = np.arange(ylim[0] - resolution, ylim[1] + 2 * resolution, resolution)
    ax.contour(x, y, vessel_mask(boxes, x, y).T.astype(float), levels=[0.5], colors="k", linewidths=1.5)
