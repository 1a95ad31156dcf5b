"""The adaptive time step: the Courant limit over the fluid particles that have a neighbour
within r_e, a separate limit (time.isolated_courant) for isolated ones (spray)."""
import numpy as np
import pytest

from conftest import case_text
from mpsflow.case import loads_case
from mpsflow.model import build_model, make_solver

L0 = 0.01
BODY = ("[[fluid_block]]\nmin = [0.0, 0.0]\nmax = [0.1, 0.1]\n"
        "[domain]\nmin = [-0.1, -0.1]\nmax = [0.4, 0.3]\n")


def first_dt(lone_at, lone_speed, overrides=()):
    """dt of the first step: a 10 x 10 block moving at 1 m/s, one more fluid particle at
    `lone_at` moving at `lone_speed` (both along x); Courant 0.2, dt at most 10 ms."""
    text = case_text(BODY, 2, end=1.0, dt=0.01).replace("dt = 0.01\n", "dt = 0.01\ncourant = 0.2\n")
    model = build_model(loads_case(text, overrides=list(overrides)).raw)
    p = model.particles
    pos = np.vstack([p.pos, [[lone_at[0], lone_at[1], 0.0]]])
    kind = np.append(p.kind, p.kind[0])
    vel = np.zeros_like(pos)
    vel[:, 0] = 1.0
    vel[-1, 0] = lone_speed
    state = {"pos": pos, "vel": vel, "pressure": np.zeros(len(kind)), "kind": kind,
             "id": np.arange(len(kind), dtype=np.int32)}
    s = make_solver(model, threads=2, state=state)
    assert (kind == kind[0]).sum() == 101 and model.params.re_n == pytest.approx(2.1 * L0)
    return s.step(1)


@pytest.mark.parametrize("speed, expected", [
    (3.0, 0.5 * L0 / 3.0),   # the lone particle binds, with its own limit 0.5
    (2.0, 0.2 * L0 / 1.0),   # its limit 0.5 l0 / 2 is longer: the block's Courant limit binds
])
def test_an_isolated_particle_has_its_own_limit(speed, expected):
    info = first_dt((0.25, 0.05), speed)  # 15 l0 from the block: no particle within r_e
    assert info["dt"] == pytest.approx(expected, rel=1e-12)
    assert info["max_speed"] == pytest.approx(speed)
    assert info["courant"] == pytest.approx(1.0 * info["dt"] / L0)  # of the connected particles


def test_a_particle_with_a_neighbour_within_re_counts_for_the_courant_limit():
    info = first_dt((0.09 + 2.0 * L0, 0.05), 3.0)  # 2 l0 from the block's last column
    assert info["dt"] == pytest.approx(0.2 * L0 / 3.0, rel=1e-12)
    assert info["courant"] == pytest.approx(0.2)


def test_isolated_courant_equal_to_courant_is_one_limit_for_all():
    info = first_dt((0.25, 0.05), 3.0, ["time.isolated_courant=0.2"])
    assert info["dt"] == pytest.approx(0.2 * L0 / 3.0, rel=1e-12)
