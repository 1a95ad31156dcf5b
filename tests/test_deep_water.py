"""Deep still water at fine resolution must stay still (docs/validation.md,
"Deep water at fine resolution"). The 2D tank at l0 = 2.5 mm is 120 layers deep:
with the reference paper's uncapped P_i + P_j gradient it breaks up within 60
steps at Δt = 5e-4 s (its repulsion grows with the absolute pressure); with the
default `mps.gradient_cap` it must keep every particle, and its spurious motion
(RMS speed) must stay at the level of the quick tanks that pass the hydrostatic
test (0.03-0.04 √(g H) at the same time): below 0.05 √(g H).
"""
import numpy as np

from mpsflow.validation.simulate import fluid, start

FINE = ["particles.spacing=0.0025"]  # the shipped 0.3 m tank, 120 layers
STEPS = 200  # 0.1 s; the uncapped form is gone by step 60
RMS_BOUND = 0.05  # of √(g H) = 1.7 m/s; measured 0.018 with the cap; uncapped 2.3, 9196 of 9480 particles lost


def still_water(overrides):
    case, model, s = start("hydrostatic2d", FINE + overrides)
    n = int(fluid(s).sum())
    s.step(STEPS)
    depth = case.raw["parameters"]["depth"]
    f = fluid(s)
    speed = np.linalg.norm(s.velocities()[f], axis=1)
    rms = np.sqrt(np.mean(speed**2)) if len(speed) else np.inf
    return n, int(f.sum()), s.info()["removed"], rms / np.sqrt(9.81 * depth)


def test_deep_fine_tank_stays_still():
    n, kept, removed, rms = still_water([])
    assert kept == n and removed == 0, f"{n - kept} fluid particles lost"
    assert rms < RMS_BOUND, f"spurious motion: RMS speed {rms:.3f} √(gH)"


def test_the_check_fails_the_uncapped_gradient():
    # The same check catches the instability it guards against.
    n, kept, removed, rms = still_water(["mps.gradient_cap=1e9"])
    print(f"uncapped: {n - kept} of {n} fluid particles lost, RMS speed {rms:.3g} √(gH)")
    assert kept < n or rms > RMS_BOUND
