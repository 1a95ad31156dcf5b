"""Still water in a tank (SPEC section 3): after settling, the time-averaged
pressure must be hydrostatic, the surface must stay put, no particle may cross
a wall and no fluid particle may be lost.

The water surface H is the top of the particles' volume: a block of K layers
starting one spacing above the wall layer (which is the tank floor, y = 0)
holds K l0 of water, which ends l0/2 above the top layer centres. The probes
are kernel averages (docs/case-format.md) on the tank's centre line.
"""
import numpy as np
import pytest

from physics import fluid, start, vertical_line

RHO, G = 1000.0, 9.81


def settle_and_average(name, overrides, t_settle, t_end, backend="cpu"):
    case, model, s = start(name, overrides, backend=backend)
    dim, l0 = model.dim, model.spacing
    depth, width = case.raw["parameters"]["depth"], case.raw["parameters"]["width"]
    H = depth + l0 / 2
    heights = np.arange(l0, H - 3 * l0, l0)        # every probe deeper than 3 l0
    pts = vertical_line(width / 2, heights, dim)
    n_fluid = int(fluid(s).sum())
    acc, count, levels = 0.0, 0, []
    from mpsflow.observers import Gauges
    gauge = Gauges({"case": {"dimension": dim}, "gauge": [{"name": "g", "position": [width / 2] * (dim - 1)}]},
                   l0, H + 10 * l0, l0)
    while s.info()["time"] < t_end - 1e-9:
        s.step()
        if s.info()["time"] >= t_settle:
            acc = acc + s.sample_pressure(pts)
            count += 1
            if count % 20 == 0:
                levels.append(gauge.sample(s)[0])
    return dict(s=s, model=model, H=H, width=width, heights=heights, pressure=acc / count,
                levels=np.array(levels), n_fluid=n_fluid)


def check(r):
    s, dim, l0 = r["s"], r["model"].dim, r["model"].spacing
    exact = RHO * G * (r["H"] - r["heights"])
    err = np.abs(r["pressure"] - exact) / exact
    assert err.max() < 0.03, f"hydrostatic error {err.max():.1%} at depth {(r['H'] - r['heights'][err.argmax()]) / l0:.1f} l0"
    assert np.all(np.abs(r["levels"] - r["H"]) < 0.5 * l0), f"surface {r['levels'].min():.4f}..{r['levels'].max():.4f} vs H {r['H']}"
    f = fluid(s)
    assert f.sum() == r["n_fluid"] and s.info()["removed"] == 0
    p = s.positions()[f]
    for a in range(dim - 1):                        # side walls at 0 and width, floor at 0
        assert p[:, a].min() > 0 and p[:, a].max() < r["width"]
    assert p[:, dim - 1].min() > 0


def test_hydrostatic_2d():
    check(settle_and_average("hydrostatic2d", [], t_settle=1.0, t_end=2.5))


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="known: in 3D the top layer, supported by only half of the pressure "
                   "gradient it needs (P = 0 on the surface), sinks 0.4 l0 into the layer below; the pressure "
                   "3.5 l0 below the surface is then 7-9 % low (docs/validation.md); the assertion stays so "
                   "that a fix shows up")
def test_hydrostatic_3d():
    check(settle_and_average("hydrostatic3d", ["parameters.width=0.08", "parameters.depth=0.15"],
                             t_settle=0.8, t_end=1.6))
