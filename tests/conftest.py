"""Shared helpers for the physics tests."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA_ENV = "MPSFLOW_VALIDATION_DATA"  # where mpsflow.validation reads the data
VALIDATION = Path(os.environ.get(DATA_ENV) or ROOT.parent / "shared" / "validation")


def case_text(body: str, dim: int, name: str = "t", spacing: float = 0.01, end: float = 0.1,
              dt: float = 5e-4) -> str:
    return (f'[case]\nname = "{name}"\ndimension = {dim}\n[particles]\nspacing = {spacing}\n'
            f"[time]\nend = {end}\ndt = {dt}\n" + body)


def require_validation_data() -> Path:
    if not VALIDATION.is_dir():
        if os.environ.get("CI"):  # CI must never skip the physics against experiments
            pytest.fail(f"validation data not found at {VALIDATION}")
        pytest.skip(f"validation data not found at {VALIDATION}")
    return VALIDATION


@pytest.fixture
def validation_dir(monkeypatch) -> Path:
    monkeypatch.setenv(DATA_ENV, str(require_validation_data()))  # the installed package reads the same folder
    return VALIDATION
