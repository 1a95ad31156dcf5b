"""The dam-break front and the hydrostatic pressure at three spacings (each
half the previous), with the observed order of convergence.

- Front: the shifted M&M error of each run (dambreak.py), and the order of
  self-convergence p = log2(‖Z₁ − Z₂‖ / ‖Z₂ − Z₃‖) of the three curves Z(T)
  (max norm on T <= 3): it needs no experiment, so it measures the solver alone.
- Hydrostatic: the maximum relative error against ρg(H − z) of each run
  (hydrostatic.py, 2D tank), and the order = least-squares slope of log error
  against log l0.
The issue sets no bound on either order: the metrics are reported, not judged.
"""
from __future__ import annotations

import numpy as np

from . import dambreak, hydrostatic
from .metrics import CaseResult, Metric, new_figure, save_figure

# quick: coarser spacings and, for the tank, a shorter average (1.0–2.0 s)
COLUMNS = {True: (10, 20, 40), False: (20, 40, 80)}
TANK_SPACING = {True: (0.02, 0.01, 0.005), False: (0.01, 0.005, 0.0025)}
TANK_WINDOW = {True: (1.0, 2.0), False: (1.0, 2.5)}
T_GRID = np.linspace(0.0, dambreak.T_MAX, 301)


def run(out, quick: bool, threads: int, overrides=()) -> CaseResult:
    fronts = [dambreak.front_history([f"columns={c}", *overrides], threads) for c in COLUMNS[quick]]
    front_err = [dambreak.front_errors(r, dambreak.GATE_SHIFT)[1].max() for r in fronts]
    curves = [np.interp(T_GRID, r["T"], r["Z"]) for r in fronts]
    d12, d23 = np.abs(curves[0] - curves[1]).max(), np.abs(curves[1] - curves[2]).max()
    tanks = [hydrostatic.settle_and_average("hydrostatic2d", [f"particles.spacing={h}", *overrides],
                                           *TANK_WINDOW[quick], threads)
             for h in TANK_SPACING[quick]]
    tank_err = [hydrostatic.relative_error(r).max() for r in tanks]
    l0 = np.array(TANK_SPACING[quick])
    tank_order = np.polyfit(np.log(l0), np.log(tank_err), 1)[0]
    cols = ", ".join(str(c) for c in COLUMNS[quick])
    res_front, res_tank = f"{cols} particles across a", "l0 = " + ", ".join(f"{h:g}" for h in l0) + " m"
    metrics = [Metric(f"front_error_shifted_{c}", e, "1", dambreak.resolution(r), None, None,
                      "M&M, gate-shifted (dambreak2d)") for c, e, r in zip(COLUMNS[quick], front_err, fronts)]
    metrics.append(Metric("front_self_convergence_order", np.log2(d12 / d23), "1", res_front, None, None,
                          f"‖Z₁ − Z₂‖ = {d12:.4f}, ‖Z₂ − Z₃‖ = {d23:.4f} (max over T <= 3)"))
    metrics += [Metric(f"pressure_error_2d_l0_{h:g}", e, "1", hydrostatic.resolution(r), None, None,
                       f"t = {TANK_WINDOW[quick][0]:g}–{TANK_WINDOW[quick][1]:g} s average")
                for h, e, r in zip(l0, tank_err, tanks)]
    metrics.append(Metric("pressure_error_order", tank_order, "1", res_tank, None, None,
                          "least-squares slope of log(max error) vs log(l0)"))
    figures = [_error_figure(out / "convergence.png", fronts, front_err, l0, tank_err),
               _front_figure(out / "fronts.png", fronts, cols)]
    return CaseResult("convergence", quick, metrics, figures)


def _error_figure(path, fronts, front_err, l0, tank_err):
    fig, ax = new_figure("Convergence: maximum relative error against the reference\n"
                         f"front: {dambreak.MM} (gate-shifted); tank: exact ρg(H − z)",
                         "l0 / (coarsest l0)", "maximum relative error")
    h_front = np.array([r["l0"] for r in fronts])
    ax.loglog(h_front / h_front[0], front_err, "o-", label="dam-break front vs Martin & Moyce (1952)")
    ax.loglog(l0 / l0[0], tank_err, "s-", label="hydrostatic tank 2D vs ρg(H − z)")
    x = np.array([1.0, 0.25])
    ax.loglog(x, 0.5 * max(front_err + tank_err) * x, "k:", label="first order")
    ax.invert_xaxis()  # finer to the right
    save_figure(fig, path)
    return path.name, "Maximum relative errors at three spacings (front: l0 = a/columns; tank: l0 as stated)."


def _front_figure(path, fronts, cols):
    fig, ax = new_figure(f"Collapsing column, a = 2.25 in, n² = 2, 2D, {cols} particles across a\n"
                         f"experiment: {dambreak.MM}", "T = t √(2g/a)", "Z = z/a (surge front)")
    T_mm, Z_mm = dambreak.data.load("martin_moyce_1952/surge_front_tabulated_ocellaris.csv").T
    ax.plot(T_mm, Z_mm, "ks", label="Martin & Moyce (1952), Table 2")
    for r in fronts:
        ax.plot(r["T"], r["Z"], "-", label=f"mpsflow, {dambreak.resolution(r)}")
    ax.set_xlim(0, 3.5)
    save_figure(fig, path)
    return path.name, f"Surge fronts at three spacings (no gate shift) against {dambreak.MM}."
