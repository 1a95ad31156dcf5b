"""A channel's centre line as a horizontal polyline with arc-length coordinate s,
and what is measured along it.

- s of a point: the arc length of its nearest point on the polyline.
- Free-surface elevation at station s: the fluid particles in the vertical
  column around the centre-line point c(s), 2 half_along long (along the local
  tangent) and 2 half_across wide (default: 2 l0 x 2 l0), are taken; particles with number
  density below `min_density` n0 (spray, drops) are ignored; the elevation is
  height of the highest particle centre, NaN where the column is dry. Both the
  free surface and the effective bed lie l0/2 beyond the outermost particle
  centres (fluid above, wall below), so measured from the wall particles'
  plane this height is the water depth: a column of n particles resting on a
  floor at z = 0 reads n l0.
- Front: the largest s of the fluid particles that are neither spray nor alone
  (no other fluid particle within r_e). A particle sliding ahead on a dry bed
  keeps n = 0.3-0.4 n0 from the wall and dummy particles alone, so the density
  cannot tell it from the water body: at l0 = 0.06 m single particles run
  0.2-0.5 m ahead of the connected water and make the front jump back and forth.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

SPRAY_DENSITY = 0.3  # n/n0 below this: a particle is an isolated drop (as in the 2D dam-break front)


class Centreline:
    def __init__(self, vertices):
        self.v = np.asarray(vertices, dtype=float)            # (k, 2) horizontal vertices
        seg = np.diff(self.v, axis=0)
        self.seg_len = np.linalg.norm(seg, axis=1)
        self.tangent = seg / self.seg_len[:, None]
        self.s0 = np.concatenate([[0.0], np.cumsum(self.seg_len)])  # s at each vertex
        self.length = float(self.s0[-1])

    def _segment(self, s):
        return np.clip(np.searchsorted(self.s0, s, side="right") - 1, 0, len(self.seg_len) - 1)

    def point(self, s) -> np.ndarray:
        s = np.asarray(s, float)
        k = self._segment(s)
        return self.v[k] + (s - self.s0[k])[..., None] * self.tangent[k]

    def coordinate(self, xy: np.ndarray) -> np.ndarray:
        """s of the nearest point of the polyline, for each row of xy (n, >=2)."""
        return self.project(xy)[0]

    def project(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """s of the nearest point of the polyline and the distance to it, for each row of xy."""
        xy = np.asarray(xy, float)[:, :2]
        best_d = np.full(len(xy), np.inf)
        best_s = np.zeros(len(xy))
        for k, (a, t, L) in enumerate(zip(self.v[:-1], self.tangent, self.seg_len)):
            along = np.clip((xy - a) @ t, 0.0, L)
            d = np.linalg.norm(xy - (a + along[:, None] * t), axis=1)
            closer = d < best_d
            best_d[closer], best_s[closer] = d[closer], self.s0[k] + along[closer]
        return best_s, best_d

    def local(self, xy: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray]:
        """Along-tangent and across offsets of points xy from the centre-line point c(s)."""
        k = int(self._segment(s))
        t = self.tangent[k]
        d = np.asarray(xy, float)[:, :2] - self.point(s)
        return d @ t, d @ np.array([-t[1], t[0]])


def surface_profile(line: Centreline, pos: np.ndarray, density: np.ndarray, stations: np.ndarray,
                    l0: float, half_along: float | None = None, half_across: float | None = None,
                    min_density: float = SPRAY_DENSITY) -> np.ndarray:
    """Free-surface elevation (m, same frame as pos) at each station; NaN where dry."""
    half_along = l0 if half_along is None else half_along
    half_across = l0 if half_across is None else half_across
    keep = density >= min_density
    pos = pos[keep]
    # only particles near the line matter: prefilter by their own coordinate
    s_all = line.coordinate(pos)
    order = np.argsort(s_all)
    pos, s_all = pos[order], s_all[order]
    # a column's points lie within this of its station in s (arc length around a corner
    # can exceed the straight distance, hence the margin)
    reach = 3.0 * (half_along + half_across)
    out = np.full(len(stations), np.nan)
    for i, s in enumerate(stations):
        lo, hi = np.searchsorted(s_all, [s - reach, s + reach])
        if lo == hi:
            continue
        cand = pos[lo:hi]
        along, across = line.local(cand, s)
        inside = (np.abs(along) <= half_along) & (np.abs(across) <= half_across)
        if np.any(inside):
            out[i] = cand[inside, 2].max()
    return out


def front(line: Centreline, pos: np.ndarray, density: np.ndarray, radius: float,
          min_density: float = SPRAY_DENSITY) -> float:
    """The largest centre-line coordinate reached by fluid that is not spray and
    has another fluid particle within `radius` (m)."""
    keep = density >= min_density
    if np.any(keep):  # the nearest other particle (the second nearest point) within radius
        nearest, _ = cKDTree(pos).query(pos[keep], k=2, distance_upper_bound=radius)
        keep[keep] = np.isfinite(nearest[:, 1])
    return float(line.coordinate(pos[keep]).max()) if np.any(keep) else float("nan")
