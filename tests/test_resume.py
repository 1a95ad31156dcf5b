"""Runs that lose nothing: checkpoint/resume, interruption, damaged checkpoints, instability."""
import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from mpsflow import checkpoint as ckpt
from mpsflow.case import load_case
from mpsflow.runner import RunError, RunInterrupted, Simulation
from physics import shipped

DAMBREAK = ["columns=10", "output.probe_interval=0.002", "time.output_interval=0.01",
            "checkpoint.every_steps=10"]


def start(out, overrides, name="dambreak2d", threads=2):
    return Simulation(load_case(shipped(name), overrides), out, threads=threads, progress=False, overrides=overrides)


def run_steps(sim, steps):
    with pytest.raises(RunInterrupted):
        sim.run(stop_after_steps=steps)


def final_state(out):
    _, arrays, meta = ckpt.newest_valid(out / "checkpoints")
    order = np.argsort(arrays["id"])
    return {k: v[order] for k, v in arrays.items()}, meta


def test_resume_equals_continuous(tmp_path):
    k = 60
    run_steps(start(tmp_path / "whole", DAMBREAK), 2 * k)
    run_steps(start(tmp_path / "parts", DAMBREAK), k)
    run_steps(Simulation.resume(tmp_path / "parts", progress=False), k)
    a, ma = final_state(tmp_path / "whole")
    b, mb = final_state(tmp_path / "parts")
    assert ma["step"] == mb["step"] == 2 * k
    for name in ckpt.ARRAYS:
        np.testing.assert_array_equal(a[name], b[name])  # bit for bit
    assert ma["time"] == mb["time"]
    for name in ("probes.csv", "gauges.csv"):
        rows_a = list(csv.reader(open(tmp_path / "whole" / name)))
        rows_b = list(csv.reader(open(tmp_path / "parts" / name)))
        assert rows_a == rows_b  # no gap, no duplicated row
        times = [float(r[0]) for r in rows_b[1:]]
        assert len(times) > 10 and np.all(np.diff(times) > 0)


def test_resume_names_settings_whose_default_changed(tmp_path, capsys):
    # A run started by an older version resumes under today's defaults; it must say where they differ.
    out = tmp_path / "run"
    run_steps(start(out, DAMBREAK), 10)
    started = json.loads((out / "case.json").read_text())
    del started["mps"]["gradient_cap"]  # a key the older version did not have
    started["mps"]["gamma"] = 0.02      # a default that changed since
    (out / "case.json").write_text(json.dumps(started))
    capsys.readouterr()
    sim = Simulation.resume(out, progress=False)
    text = capsys.readouterr().out
    assert "mps.gradient_cap is 10.0 now but was not a setting" in text
    assert "mps.gamma is 0.01 now but was 0.02" in text
    assert text.count("when the run started") == 2
    assert sim.raw["mps"]["gamma"] == 0.01


def test_sigint_leaves_a_resumable_checkpoint(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "mpsflow.cli", "run", "hydrostatic2d", "--out", str(out), "--quiet",
           "--threads", "1", "--set", "time.end=50", "--set", "checkpoint.every_minutes=100"]
    child = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while time.time() < deadline and not (out / "probes.csv").exists():
        time.sleep(0.1)
    while time.time() < deadline and sum(1 for _ in open(out / "probes.csv")) < 20:
        time.sleep(0.1)  # some steps beyond the initial checkpoint
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=60)
    assert child.returncode == 130, err
    assert "interrupted by SIGINT" in err and f"mpsflow resume {out}" in err
    arrays, meta = ckpt.load(sorted((out / "checkpoints").glob("*.npz"))[-1])[0:2]
    assert meta["step"] > 0
    sim = Simulation.resume(out, progress=False)
    assert sim.solver.info()["step"] == meta["step"]
    run_steps(sim, 5)
    assert final_state(out)[1]["step"] == meta["step"] + 5


def test_truncated_newest_checkpoint_falls_back(tmp_path, capsys):
    out = tmp_path / "run"
    run_steps(start(out, DAMBREAK), 35)  # checkpoints at 0, 10, 20, 30, 35; the newest 3 kept
    files = sorted((out / "checkpoints").glob("*.npz"))
    assert [f.name for f in files] == [f"checkpoint_{s:010d}.npz" for s in (20, 30, 35)]
    data = files[-1].read_bytes()
    files[-1].write_bytes(data[: len(data) // 2])
    sim = Simulation.resume(out, progress=False)
    assert "skipping damaged checkpoint checkpoint_0000000035.npz" in capsys.readouterr().out
    assert sim.resumed_from == files[-2].name and sim.solver.info()["step"] == 30


def test_corrupt_checkpoint_is_detected(tmp_path):
    out = tmp_path / "run"
    run_steps(start(out, DAMBREAK), 12)
    newest = sorted((out / "checkpoints").glob("*.npz"))[-1]
    with np.load(newest) as z:
        saved = {k: z[k] for k in z.files}
    saved["pos"] = saved["pos"].copy()
    saved["pos"][0, 0] += 1e-9  # one changed value under the old checksum
    np.savez(newest, **saved)
    with pytest.raises(ckpt.CheckpointError, match="checksum mismatch"):
        ckpt.load(newest)
    assert Simulation.resume(out, progress=False).solver.info()["step"] == 10


def test_absurd_time_step_stops_with_diagnostic(tmp_path):
    out = tmp_path / "run"
    sim = start(out, ["time.dt=0.05", "time.end=2.0", "time.output_interval=0.5", "output.probe_interval=0.05"],
                name="hydrostatic2d")
    with pytest.raises(RunError) as e:
        sim.run()
    msg = str(e.value)
    assert "after step" in msg and "id " in msg and str(out / "checkpoints") in msg
    assert any(w in msg for w in ("unstable", "non-finite", "did not converge"))
    path, arrays, meta = ckpt.newest_valid(out / "checkpoints")
    assert np.isfinite(arrays["pos"]).all() and np.isfinite(arrays["vel"]).all()
    assert Simulation.resume(out, progress=False).solver.info()["step"] == meta["step"]
