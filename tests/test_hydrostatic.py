"""Still water in a tank (SPEC section 3): after settling, the time-averaged
pressure must be hydrostatic, the surface must stay put, no particle may cross
a wall and no fluid particle may be lost. The runs and measures are those of
the validation case `hydrostatic` at its quick size (mpsflow.validation.hydrostatic).
"""
import pytest

from mpsflow.validation.hydrostatic import (SETUPS, SURFACE_BOUND, fluid_contained, relative_error,
                                            settle_and_average, surface_deviation)

__all__ = ["check", "settle_and_average"]


def check(r):
    l0 = r["model"].spacing
    err = relative_error(r)
    assert err.max() < 0.03, f"hydrostatic error {err.max():.1%} at depth {(r['H'] - r['heights'][err.argmax()]) / l0:.1f} l0"
    assert surface_deviation(r) < SURFACE_BOUND, f"surface {r['levels'].min():.4f}..{r['levels'].max():.4f} vs H {r['H']}"
    assert fluid_contained(r)


def quick(dim):
    st = SETUPS[(dim, True)]
    return settle_and_average(st.case, st.overrides, st.t_settle, st.t_end)


def test_hydrostatic_2d():
    check(quick(2))


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="known: in 3D the top layer, supported by only half of the pressure "
                   "gradient it needs (P = 0 on the surface), sinks 0.4 l0 into the layer below; the pressure "
                   "3.5 l0 below the surface is then 7-9 % low (docs/validation.md); the assertion stays so "
                   "that a fix shows up")
def test_hydrostatic_3d():
    check(quick(3))
