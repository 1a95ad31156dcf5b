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


def refuse_to_replace(overwrite: bool, *paths) -> None:
    """An output file that exists is replaced only with --overwrite (checked before any work)."""
    for p in paths:
        if p is not None and Path(p).exists() and not overwrite:
            raise CaseError(f"{p} exists: pass --overwrite to replace it, or name another file")


def cmd_inspect(a) -> int:
    from .inspect import draw_geometry, format_report, inspect_case
    case = load_case(case_path(a.case), a.overrides)
    picture = Path(a.picture or f"{case.raw['case']['name']}_geometry.png")
    refuse_to_replace(a.overwrite, picture, a.json)
    report, model = inspect_case(case.raw, a.threads)
    print(format_report(report))
    draw_geometry(model, picture)
    print(f"picture of the initial geometry: {picture}")
    if a.json:
        Path(a.json).write_text(json.dumps(report, indent=2) + "\n")
    return 0


def cmd_bench(a) -> int:
    from .bench import run
    try:
        threads = [int(t) for t in a.threads.split(",")]
    except ValueError:
        raise CaseError(f"--threads {a.threads}: expected comma-separated thread counts, e.g. 1,2") from None
    if a.start_from and a.case:
        raise CaseError("--from and --case: give one (--from takes the case of the run folder)")
    if a.interleave < 0 or (a.interleave and (len(threads) < 2 or a.backend != "cpu")):
        raise CaseError(f"--interleave {a.interleave}: expected a number of steps >= 1, with two or more "
                        "--threads counts on the cpu backend (0: the thread counts one after another)")
    refuse_to_replace(a.overwrite, a.json)
    run(a.case or "dambreak3d", a.overrides, threads, a.backend, a.steps, a.warmup, a.until, a.json,
        start_from=a.start_from, interleave=a.interleave)
    return 0


def _numbers(text: str, option: str) -> list[float]:
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        values = []
    if not values or any(v <= 0 for v in values):
        raise CaseError(f"{option} {text!r}: expected positive numbers separated by commas, e.g. 0.58,0.68")
    return values


def cmd_study_bend(a) -> int:
    from .studies.bend import run_study
    levels, times = _numbers(a.levels, "--levels"), _numbers(a.times, "--times")
    run_study(Path(a.out), levels, a.spacing, a.end, times, a.backend, a.threads, a.overrides,
              progress=not a.quiet)
    print(f"mpsflow study bend: results in {a.out} (per level: {a.out}/level_*/; comparison: profiles.png, "
          f"probe_maxima.png/.csv, timing.csv)")
    print((Path(a.out) / "timing.csv").read_text().rstrip())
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
    i.add_argument("--overwrite", action="store_true", help="replace an existing picture or JSON file")
    i.set_defaults(func=cmd_inspect)
    b = sub.add_parser("bench", help="time the solver on a benchmark case (output off) and print a table")
    b.add_argument("--case", help="dambreak3d (l0 = 0.02 m; the default), bend (the bend case at l0 = 0.03 m), "
                   "or any case name/file")
    b.add_argument("--from", dest="start_from", metavar="DIR",
                   help="start from the newest checkpoint of this `mpsflow run` result folder (its case)")
    b.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    b.add_argument("--steps", type=int, default=20, help="timed steps (default 20)")
    b.add_argument("--until", type=float, help="instead of --steps: time until this simulated time (s)")
    b.add_argument("--warmup", type=int, default=3, help="untimed steps first (default 3)")
    b.add_argument("--threads", default="0", help="comma-separated CPU thread counts, 0 = all cores (default 0)")
    b.add_argument("--interleave", type=int, default=0, metavar="STEPS",
                   help="time the --threads counts in turn along one run, STEPS steps each, so that a drift "
                        "in the machine's speed falls on all alike (default 0: one run per count, in order)")
    b.add_argument("--backend", default="cpu", choices=["cpu", "cuda"])
    b.add_argument("--json", help="also write the numbers to this JSON file")
    b.add_argument("--overwrite", action="store_true", help="replace an existing JSON file")
    b.set_defaults(func=cmd_bench)
    st = sub.add_parser("study", help="run and compare several runs of a case")
    studies = st.add_subparsers(dest="study", required=True)
    sb = studies.add_parser("bend", help="the dam break through the 90-degree bend for several water levels "
                           "(resumable: rerun the same command to continue)")
    sb.add_argument("--levels", default="0.58,0.68,0.78", help="initial water levels [m] (default: %(default)s)")
    sb.add_argument("--spacing", type=float, default=0.03, help="particle spacing l0 [m] (default: %(default)s)")
    sb.add_argument("--out", required=True, help="study folder: one subfolder per level, comparisons on top")
    sb.add_argument("--end", type=float, help="simulated end time [s] (default: the case's, 10 s)")
    sb.add_argument("--times", default="3,5,7", help="times of the profiles and snapshots [s]; the surface "
                   "velocity map is drawn at the last (default: %(default)s)")
    sb.add_argument("--threads", type=int, default=0, help="CPU threads (default: all cores)")
    sb.add_argument("--backend", default="cpu", choices=["cpu", "cuda", "auto"])
    sb.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case key for every level, e.g. --set time.output_interval=0.25")
    sb.add_argument("--quiet", action="store_true", help="no progress bar")
    sb.set_defaults(func=cmd_study_bend)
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
    from .post.results import ResultError
    from .runner import RunError, RunInterrupted
    from .validation import DataError
    a = parser().parse_args(argv)
    try:
        return a.func(a)
    except RunInterrupted as e:
        print(f"mpsflow: {e}", file=sys.stderr)
        return 130
    except (CaseError, RunError, ResultError, DataError) as e:
        print(f"mpsflow: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mpsflow: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
