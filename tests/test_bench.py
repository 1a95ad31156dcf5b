"""`mpsflow bench`: its numbers are consistent with each other and with a plain run."""
import json

import pytest

from mpsflow import bench
from mpsflow.cli import main
from physics import start


def test_bench_numbers_agree_with_a_plain_run(tmp_path, capsys):
    out = tmp_path / "b.json"
    r = bench.run("hydrostatic2d", [], [1], "cpu", steps=4, warmup=2, until=None, json_path=str(out))
    assert json.loads(out.read_text())["runs"][0]["steps"] == 4
    row = r["runs"][0]
    assert row["particles"] == sum(r["counts"].values())
    assert row["wall_seconds_per_simulated_second"] == pytest.approx(row["seconds_per_step"] / row["mean_dt"])
    assert row["particle_steps_per_second"] == pytest.approx(row["particles"] / row["seconds_per_step"])
    assert sum(row["stages"].values()) <= row["seconds_per_step"]
    # the same 6 steps without the harness take the same pressure iterations
    _, _, s = start("hydrostatic2d", [], threads=1)
    s.step(2)
    it0 = s.ppe_iterations_total()
    s.step(4)
    assert row["ppe_iterations_per_step"] == (s.ppe_iterations_total() - it0) / 4
    assert "speed-up" not in capsys.readouterr().out  # one thread count: no speed-up line


def test_bench_rejects_bad_thread_list(capsys):
    assert main(["bench", "--case", "hydrostatic2d", "--threads", "1,two"]) == 2
    assert "--threads 1,two" in capsys.readouterr().err
