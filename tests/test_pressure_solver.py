"""The pressure solve: every preconditioner gives the same pressure (they change
how CG gets there, not where), and multigrid needs far fewer iterations than
Jacobi. The pressures are those of the first steps of a dam break, where the
whole column is loaded."""
import numpy as np
import pytest

from physics import start

PRECONDITIONERS = ("jacobi", "polynomial", "block_sgs", "multigrid")
CASES = {2: ("dambreak2d", ["columns=20"]), 3: ("dambreak3d", ["particles.spacing=0.04"])}
TOLERANCE = 1e-10  # tight, so that the solves' differences are far below the pressure's scale


def pressures_after(dim, preconditioner, steps=3):
    name, overrides = CASES[dim]
    _, _, s = start(name, overrides + [f"solver.preconditioner={preconditioner}",
                                       f"solver.tolerance={TOLERANCE}"])
    iterations = [s.step()["ppe_iterations"] for _ in range(steps)]
    order = np.argsort(s.ids())
    return s.pressures()[order], iterations


@pytest.mark.parametrize("dim", [2, 3])
def test_preconditioners_agree(dim):
    ref, it_jacobi = pressures_after(dim, "jacobi")
    scale = np.abs(ref).max()
    assert scale > 0
    for pc in PRECONDITIONERS[1:]:
        p, it = pressures_after(dim, pc)
        # Same start, same matrices: the pressures differ by the solve's residual only.
        assert np.abs(p - ref).max() < 1e-6 * scale, pc
        if pc == "multigrid":
            assert max(it) * 3 < min(it_jacobi), (it, it_jacobi)
