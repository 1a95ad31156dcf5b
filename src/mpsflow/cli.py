"""The `mpsflow` command."""
from __future__ import annotations

import argparse
import json
import os
import sys
from importlib import resources
from pathlib import Path

from .case import CaseError, load_case


def shipped_cases() -> dict[str, Path]:
    folder = resources.files("mpsflow") / "cases"
    return {Path(str(p)).stem: Path(str(p)) for p in folder.iterdir() if str(p).endswith(".toml")}


def case_path(name: str) -> Path:
    p = Path(name)
    if p.exists() or p.suffix == ".toml":
        return p
    cases = shipped_cases()
    if name in cases:
        return cases[name]
    raise CaseError(f"{name}: no such case file, and no shipped case of that name "
                    f"(shipped: {', '.join(sorted(cases))})")


def _add_case_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("case", help="a case file (TOML) or the name of a shipped case (see `mpsflow cases`)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case key, e.g. --set time.end=0.5 (repeatable)")
    p.add_argument("--threads", type=int, default=0, help="CPU threads (default: all cores)")


def _report(s: dict, out) -> int:
    print(f"{s['case']}: {s['status']}, {s['steps']} steps to t = {s['simulated_time']:.4g} s in "
          f"{s['wall_seconds']:.1f} s ({s['backend']}), mean PPE iterations {s['ppe_iterations']['mean']:.1f}; "
          f"results in {out}")
    return 0


def cmd_run(a) -> int:
    from .runner import Simulation
    if a.resume:
        return _report(Simulation.resume(Path(a.out), a.threads, progress=not a.quiet).run(), a.out)
    case = load_case(case_path(a.case), a.overrides)
    sim = Simulation(case, Path(a.out), a.backend, a.threads, a.overwrite, progress=not a.quiet,
                     overrides=a.overrides)
    return _report(sim.run(), a.out)


def cmd_resume(a) -> int:
    from .runner import Simulation
    return _report(Simulation.resume(Path(a.out), a.threads, progress=not a.quiet).run(), a.out)


def cmd_inspect(a) -> int:
    from .inspect import draw_geometry, format_report, inspect_case
    case = load_case(case_path(a.case), a.overrides)
    report, model = inspect_case(case.raw, a.threads)
    print(format_report(report))
    picture = Path(a.picture or f"{case.raw['case']['name']}_geometry.png")
    draw_geometry(model, picture)
    print(f"picture of the initial geometry: {picture}")
    if a.json:
        Path(a.json).write_text(json.dumps(report, indent=2) + "\n")
    return 0


def cmd_cases(a) -> int:
    for name, path in sorted(shipped_cases().items()):
        case = load_case(path)
        print(f"{name:20s} {case.raw['case']['dimension']}D  {case.raw['case']['description']}")
    return 0


def cmd_validate(a) -> int:
    from .runner import prepare_out_dir
    from .validation import CASES, data_dir, validate
    unknown = [n for n in a.names if n not in CASES]
    if unknown:
        raise CaseError(f"unknown validation case(s) {', '.join(unknown)}; allowed: {', '.join(CASES)}")
    data_dir()  # before the result folder is touched
    out = Path(a.out)
    prepare_out_dir(out, a.overwrite)
    results = validate(a.names, out, a.quick, a.threads or os.cpu_count() or 1, a.overrides)
    failed = [f"{r.name}.{m.name}" for r in results for m in r.metrics if m.passed is False]
    print(f"report: {out / 'report.md'}; " + (f"{len(failed)} metric(s) failed: {', '.join(failed)}"
                                              if failed else "all metrics passed"))
    return 1 if failed else 0


def parser() -> argparse.ArgumentParser:
    from . import __version__
    ap = argparse.ArgumentParser(prog="mpsflow", description="Semi-implicit MPS free-surface flow solver")
    ap.add_argument("--version", action="version", version=f"mpsflow {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a case")
    _add_case_args(r)
    r.add_argument("--out", required=True, help="result folder (must be empty or new)")
    r.add_argument("--backend", default="cpu", choices=["cpu", "cuda", "auto"])
    r.add_argument("--overwrite", action="store_true", help="replace a non-empty result folder")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--resume", action="store_true", help="continue the run in --out from its newest checkpoint")
    r.set_defaults(func=cmd_run)
    rs = sub.add_parser("resume", help="continue an interrupted run from its newest valid checkpoint")
    rs.add_argument("out", help="the result folder of the run")
    rs.add_argument("--threads", type=int, default=0, help="CPU threads (default: as the run was started)")
    rs.add_argument("--quiet", action="store_true", help="no progress bar")
    rs.set_defaults(func=cmd_resume)
    i = sub.add_parser("inspect", help="validate a case and report its particles without time stepping")
    _add_case_args(i)
    i.add_argument("--json", help="also write the report as JSON to this file")
    i.add_argument("--picture", help="PNG of the initial geometry (default: NAME_geometry.png)")
    i.set_defaults(func=cmd_inspect)
    from .validation import CASES
    v = sub.add_parser("validate", help="run the validation cases against experiments and write a report "
                       "(exit status 1 when a metric fails)")
    v.add_argument("names", nargs="*", metavar="NAME",
                   help=f"validation cases (default: all): {', '.join(CASES)}")
    v.add_argument("--quick", action="store_true", help="the CI-sized versions (coarse, minutes)")
    v.add_argument("--out", required=True, help="result folder (must be empty or new)")
    v.add_argument("--threads", type=int, default=0, help="CPU threads (default: all cores)")
    v.add_argument("--overwrite", action="store_true", help="replace a non-empty result folder")
    v.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key of every case run, e.g. --set mps.gamma=0.5 (to study a setting)")
    v.set_defaults(func=cmd_validate)
    c = sub.add_parser("cases", help="list the shipped cases")
    c.set_defaults(func=cmd_cases)
    return ap


def main(argv=None) -> int:
    from .runner import RunError, RunInterrupted
    from .validation import DataError
    a = parser().parse_args(argv)
    try:
        return a.func(a)
    except RunInterrupted as e:
        print(f"mpsflow: {e}", file=sys.stderr)
        return 130
    except (CaseError, RunError, DataError) as e:
        print(f"mpsflow: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mpsflow: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
