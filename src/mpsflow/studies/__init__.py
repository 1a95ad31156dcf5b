"""Studies: several runs of one case (parameters varied) and their comparison."""
from __future__ import annotations

import json
from pathlib import Path

from ..case import load_case
from ..runner import RunError, RunInterrupted, Simulation


class StudyError(RunError):
    """A study that cannot start or continue (a user-facing message)."""


def run_or_resume(out: Path, case_file, overrides: list[str], backend: str, threads: int, progress: bool,
                  label: str, command: str) -> dict:
    """Run one member of a study into `out`, or resume it, or leave it if completed; returns its
    summary. `label` starts the progress lines, `command` is the one to rerun after an interruption."""
    out = Path(out)
    summary_path = out / "summary.json"
    if summary_path.exists():
        earlier = json.loads((out / "run.json").read_text())["overrides"]
        if earlier != overrides:
            raise StudyError(f"{out} holds a run with other settings ({' '.join(earlier)}) than asked "
                             f"({' '.join(overrides)}): choose another --out")
        status = json.loads(summary_path.read_text())["status"]
        if status == "completed":
            print(f"{label}: {out.name} already completed, not run again")
            return json.loads(summary_path.read_text())
        if status.startswith("failed"):
            raise StudyError(f"{out}: the run failed earlier ({status}); remove the folder to run it again")
        sim = Simulation.resume(out, threads, progress=progress)
    else:
        sim = Simulation(load_case(case_file, overrides), out, backend, threads, progress=progress,
                         overrides=overrides)
    try:
        return sim.run()
    except RunInterrupted as e:
        raise RunInterrupted(f"{e}; or rerun the same {command} command to continue the study") from None
