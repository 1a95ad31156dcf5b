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


def test_bench_from_a_run_folder_times_its_checkpoint_state(tmp_path, capsys):
    from mpsflow import checkpoint as ckpt
    from mpsflow.case import load_case
    from mpsflow.model import build_model, make_solver
    from mpsflow.runner import RunInterrupted, Simulation
    from physics import shipped
    overrides = ["columns=10", "checkpoint.every_steps=10"]
    out = tmp_path / "run"
    with pytest.raises(RunInterrupted):
        Simulation(load_case(shipped("dambreak2d"), overrides), out, threads=1, progress=False,
                   overrides=overrides).run(stop_after_steps=30)
    _, arrays, meta = ckpt.newest_valid(out / "checkpoints")
    assert meta["step"] == 30
    r = bench.run(None, [], [1], "cpu", steps=4, warmup=0, until=None, json_path=None, start_from=str(out))
    row = r["runs"][0]
    assert row["steps"] == 4 and row["start_time"] == meta["time"]
    assert "from checkpoint_0000000030.npz" in capsys.readouterr().out
    # the same 4 steps from the same state, without the harness
    s = make_solver(build_model(load_case(shipped("dambreak2d"), overrides).raw), "cpu", 1, state=arrays)
    s.step(4)
    assert row["ppe_iterations_per_step"] == s.ppe_iterations_total() / 4


def test_bench_from_refuses_a_folder_without_a_run(tmp_path, capsys):
    assert main(["bench", "--from", str(tmp_path)]) == 2
    assert f"--from {tmp_path}: not a result folder" in capsys.readouterr().err
    assert main(["bench", "--from", str(tmp_path), "--case", "dambreak3d"]) == 2
    assert "--from and --case" in capsys.readouterr().err


def test_interleaved_thread_counts_share_one_run(capsys):
    r = bench.run("hydrostatic2d", [], [1, 2], "cpu", steps=6, warmup=2, until=None, json_path=None, interleave=2)
    one, two = r["runs"]
    assert (one["threads"], two["threads"]) == (1, 2)
    assert one["steps"] == two["steps"] == 6
    assert len(one["stretch_seconds_per_step"]) == len(two["stretch_seconds_per_step"]) == 3
    # stretches of equal length: the row's time per step is their mean
    for row in (one, two):
        assert row["seconds_per_step"] == pytest.approx(sum(row["stretch_seconds_per_step"]) / 3)
    # one run: the counts take turns after the same warm-up, and together time its 12 steps (the
    # 2-thread stretches group the reductions differently: the same clock to rounding)
    _, _, s = start("hydrostatic2d", [], threads=1)
    s.step(2)
    assert one["start_time"] == s.info()["time"] and two["start_time"] > one["start_time"]
    s.step(12)
    end = one["start_time"] + one["simulated_seconds"] + two["simulated_seconds"]
    assert end == pytest.approx(s.info()["time"], rel=1e-9)
    assert "interleaved every 2 steps; over 3 pairs of stretches" in capsys.readouterr().out


@pytest.mark.parametrize("args", [["--threads", "2"], ["--threads", "1,2", "--backend", "cuda"],
                                  ["--threads", "1,2", "--interleave", "-1"]])
def test_bench_rejects_interleave_without_two_cpu_thread_counts(args, capsys):
    extra = [] if "--interleave" in args else ["--interleave", "5"]
    assert main(["bench", "--case", "hydrostatic2d", *args, *extra]) == 2
    assert "--interleave" in capsys.readouterr().err
