"""2D dam break against Martin & Moyce (1952), a = 2.25 in, n^2 = 2.

Surge front: the largest x of the fluid particles that are not isolated
(number density >= 0.3 n0), measured from the wall layer, over a; the water
column initially spans particle centres l0..a, so Z(0) = 1. As documented in
../shared/validation/martin_moyce_1952/SOURCE.md, the experiment lags at early
times because its gate took time to open; the comparison shifts the
experimental clock by 0.175 in T (the shift used by Lethe and others), i.e.
Z_sim(T - 0.175) is compared with Z_exp(T). Data: Martin & Moyce, Phil. Trans.
R. Soc. A 244 (1952), Table 2 (typed in by Ocellaris).
"""
import numpy as np

from physics import fluid, start

A, G = 0.05715, 9.81
GATE_SHIFT = 0.175


def front_history(overrides, backend="cpu"):
    case, model, s = start("dambreak2d", overrides, backend=backend)
    n0, scale = model.lattice["n0_n"], np.sqrt(2 * G / A)
    n_fluid = int(fluid(s).sum())
    T, Z = [0.0], [1.0]
    while s.info()["time"] * scale < 3.0:
        s.step()
        f = fluid(s) & (s.number_densities() >= 0.3 * n0)
        T.append(s.info()["time"] * scale)
        Z.append(s.positions()[f, 0].max() / A)
    return np.array(T), np.array(Z), s, n_fluid


def test_surge_front_matches_martin_moyce(validation_dir):
    check_front(validation_dir, "cpu")


def check_front(validation_dir, backend):
    data = np.loadtxt(validation_dir / "martin_moyce_1952" / "surge_front_tabulated_ocellaris.csv",
                      delimiter=",", skiprows=1)
    T_exp, Z_exp = data[data[:, 0] <= 3.0].T
    T, Z, s, n_fluid = front_history(["columns=20"], backend)
    Z_sim = np.interp(T_exp - GATE_SHIFT, T, Z)
    err = np.abs(Z_sim - Z_exp) / Z_exp
    assert err.max() < 0.10, f"front error {err.max():.1%} at T = {T_exp[err.argmax()]}"
    # the front never outruns Ritter's ideal dry-bed front, dZ/dT = 2 in these units
    z = np.interp([0.5, 1.5, 2.5, 3.0], T, Z)
    assert np.all(np.diff(z) / np.diff([0.5, 1.5, 2.5, 3.0]) < 2.0)
    # nothing is lost and the fluid stays in the tank
    assert int(fluid(s).sum()) == n_fluid
    p = s.positions()[fluid(s)]
    assert p[:, 0].min() > 0 and p[:, 0].max() < 6 * A and p[:, 1].min() > 0
