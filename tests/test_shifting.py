"""Particle shifting (docs/method.md, docs/validation.md "Particle shifting").

Without it, the disordered packing of violent flow makes the wall pressure flip
sign from one step to the next at fine resolution (the symmetric gradient's
P_i part over-answers pressure changes). The measure is the RMS over the wall
particles of the second time difference P(n+1) - 2 P(n) + P(n-1): zero for a
smooth signal, twice the amplitude for a period-2 flip.
"""
import numpy as np
import pytest

from mpsflow import _core
from mpsflow.geometry import WALL
from mpsflow.validation.simulate import start

RHO_G_H = 1000 * 9.81 * 0.3  # the Lobovsky column, H = 0.3 m
SPACING, TAU = 0.005, 4.6    # 60 particles across H; τ = t √(g/H), after the first impact
FLIP_BOUND = 0.6             # ρgH; measured: default 0.20, other A in 0.5-6: 0.06-0.39; off: 1.48


def wall_flipping(overrides):
    _, _, s = start("lobovsky2d", [f"spacing={SPACING}", *overrides])
    t_end = TAU / np.sqrt(9.81 / 0.3)
    while s.info()["time"] < t_end:
        s.step()
    p = []
    for _ in range(4):
        s.step()
        p.append(s.pressures()[np.argsort(s.ids())])
    kinds = s.kinds()[np.argsort(s.ids())]
    p = np.array(p)
    second = p[3] - 2 * p[2] + p[1]
    wall = (kinds == WALL) & (np.abs(p[3]) + np.abs(p[2]) > 0)  # wet wall particles
    assert wall.sum() > 100
    return np.sqrt(np.mean(second[wall] ** 2)) / RHO_G_H


def test_wall_pressure_does_not_flip():
    flip = wall_flipping([])
    assert flip < FLIP_BOUND, f"wall pressure flips: RMS second difference {flip:.2f} ρgH"


def test_the_check_finds_the_flipping_without_shifting():
    flip = wall_flipping(["mps.shifting=0"])
    print(f"without shifting: RMS second difference {flip:.2f} ρgH")
    assert flip > FLIP_BOUND


@pytest.mark.parametrize("dim", [2, 3])
def test_concentration_of_the_ideal_lattice(dim):
    # The Wendland sums over the ideal lattice that normalise the shifting's C (within re_n)
    # and the pressure source's C (within re_c), from direct sums.
    l0, re, re_c = 0.01, 0.021, 0.026
    k = _core.lattice_constants(dim, l0, re, 0.021, re_c)
    g = np.arange(-3, 4)
    pts = np.array(np.meshgrid(*[g] * dim)).reshape(dim, -1).T * l0
    r = np.linalg.norm(pts, axis=1)
    for key, radius in (("c0", re), ("c0_source", re_c)):
        q = r[(r > 0) & (r < radius)] / radius
        assert k[key] == pytest.approx(np.sum((1 - q) ** 4 * (1 + 4 * q)), rel=1e-12)
