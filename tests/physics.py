"""Helpers shared by the physics tests: run a shipped case with overrides."""
from __future__ import annotations

from importlib import resources

import numpy as np

from mpsflow.case import load_case
from mpsflow.model import build_model, make_solver

FLUID = 0


def shipped(name: str) -> str:
    return str(resources.files("mpsflow") / "cases" / f"{name}.toml")


def start(name: str, overrides=(), threads: int = 2, backend: str = "cpu"):
    case = load_case(shipped(name), list(overrides))
    model = build_model(case.raw)
    return case, model, make_solver(model, backend, threads)


def fluid(solver):
    return solver.kinds() == FLUID


def vertical_line(x_horizontal, heights, dim: int) -> np.ndarray:
    pts = np.zeros((len(heights), 3))
    pts[:, : dim - 1] = x_horizontal
    pts[:, dim - 1] = heights
    return pts
