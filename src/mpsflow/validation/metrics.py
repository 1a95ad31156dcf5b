"""A validation metric: a number, its unit, the bound it must meet and the
resolution it was measured at; and the figures of a case (matplotlib, Agg)."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


@dataclass
class Metric:
    name: str
    value: float
    unit: str
    resolution: str
    # "max": pass when value <= tolerance; "range": pass when tolerance[0] <= value <= tolerance[1];
    # None: reported for information, no acceptance bound (not counted as pass or fail)
    bound: str | None = "max"
    tolerance: float | list | None = None
    note: str = ""
    passed: bool | None = field(init=False)

    def __post_init__(self):
        self.value = float(self.value)
        if self.bound == "max":
            self.passed = bool(self.value <= self.tolerance)
        elif self.bound == "range":
            lo, hi = self.tolerance
            self.passed = bool(lo <= self.value <= hi)
        else:
            self.passed = None

    @property
    def verdict(self) -> str:
        return {True: "pass", False: "FAIL", None: "info"}[self.passed]

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class CaseResult:
    name: str
    quick: bool
    metrics: list[Metric]
    figures: list[tuple[str, str]]  # (file name in the case folder, caption)
    wall_seconds: float = 0.0

    @property
    def passed(self) -> bool:
        return all(m.passed is not False for m in self.metrics)


def new_figure(title: str, xlabel: str, ylabel: str, size=(7.0, 4.5)):
    fig, ax = plt.subplots(figsize=size)
    ax.set_title("\n".join(textwrap.fill(line, 100) for line in title.split("\n")), fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    return fig, ax


def save_figure(fig, path: Path) -> None:
    for ax in fig.axes:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
