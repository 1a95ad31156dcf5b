"""Start a shipped case with overrides and read the solver's state (shared by
the validation cases and the physics tests)."""
from __future__ import annotations

import numpy as np

from ..case import load_case
from ..geometry import FLUID
from ..model import build_model, make_solver


def shipped(name: str) -> str:
    """The file of the shipped case `name` (cli.shipped_cases lists them)."""
    from ..cli import shipped_cases
    return str(shipped_cases()[name])


def start(name: str, overrides=(), threads: int = 2, backend: str = "cpu"):
    """(case, model, solver) at t = 0 for the shipped case `name`."""
    case = load_case(shipped(name), list(overrides))
    model = build_model(case.raw)
    return case, model, make_solver(model, backend, threads)


def fluid(solver) -> np.ndarray:
    return solver.kinds() == FLUID


def vertical_line(x_horizontal, heights, dim: int) -> np.ndarray:
    pts = np.zeros((len(heights), 3))
    pts[:, : dim - 1] = x_horizontal
    pts[:, dim - 1] = heights
    return pts
