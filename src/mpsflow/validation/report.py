"""metrics.json per case and report.md collecting figures and metrics."""
from __future__ import annotations

import json
from pathlib import Path

from ..io.files import atomic_write_text
from .metrics import CaseResult


def write_metrics(folder: Path, result: CaseResult) -> None:
    body = {"case": result.name, "quick": result.quick, "passed": result.passed,
            "wall_seconds": result.wall_seconds, "metrics": [m.as_dict() for m in result.metrics],
            "figures": [name for name, _ in result.figures]}
    atomic_write_text(folder / "metrics.json", json.dumps(body, indent=2, ensure_ascii=False) + "\n")


def _bound(m) -> str:
    if m.bound == "max":
        return f"≤ {m.tolerance:.4g}"
    if m.bound == "range":
        return f"{m.tolerance[0]:.4g} … {m.tolerance[1]:.4g}"
    return "—"


def write_report(out: Path, results: list[CaseResult], header: str) -> None:
    lines = ["# mpsflow validation report", "", header, "",
             "| case | metric | value | unit | bound | result | resolution | note |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results:
        for m in r.metrics:
            lines.append(f"| {r.name} | `{m.name}` | {m.value:.4g} | {m.unit} | {_bound(m)} | {m.verdict if m.passed is not False else '**FAIL**'} | "
                         f"{m.resolution} | {m.note.replace('|', '/')} |")
    for r in results:
        lines += ["", f"## {r.name} ({'quick' if r.quick else 'full'}: {'passed' if r.passed else 'FAILED'}, "
                  f"{r.wall_seconds:.0f} s)", ""]
        for name, caption in r.figures:
            lines += [f"![{caption}]({r.name}/{name})", "", f"*{caption}*", ""]
    atomic_write_text(out / "report.md", "\n".join(lines) + "\n")
