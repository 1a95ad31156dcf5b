"""The command line and the result folder: files, shapes, refusals."""
import csv
import json
import subprocess
import sys
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

from physics import shipped

MPSFLOW = [sys.executable, "-m", "mpsflow.cli"]


def mpsflow(*args, check=True):
    r = subprocess.run(MPSFLOW + list(args), capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"mpsflow {' '.join(args)} failed ({r.returncode}):\n{r.stderr}")
    return r


@pytest.fixture(scope="module")
def tank_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "tank"
    mpsflow("run", "hydrostatic2d", "--out", str(out), "--quiet", "--threads", "2",
            "--set", "time.end=0.05", "--set", "time.output_interval=0.02")
    return out


def test_run_writes_every_output(tank_run):
    out = tank_run
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["steps"] == 100 and summary["simulated_time"] == pytest.approx(0.05)
    counts = summary["particles"]["initial"]
    assert counts == {"fluid": 570, "wall": 119, "dummy": 250}
    assert summary["particles"]["removed"] == 0
    for stage in ("neighbor_search", "viscosity_gravity", "collision", "number_density", "free_surface",
                  "ppe_assembly", "ppe_solve", "pressure_gradient", "particle_shifting"):
        assert summary["stage_seconds"][stage] >= 0
    assert summary["ppe_iterations"]["mean"] > 0
    # snapshots: t = 0, 0.02, 0.04 and the end
    files = [d.get("file") for d in ET.parse(out / "hydrostatic2d.pvd").getroot().iter("DataSet")]
    assert len(files) == 4
    mesh = meshio.read(out / files[-1])
    n = sum(counts.values())
    assert mesh.points.shape == (n, 3)
    assert mesh.point_data["velocity"].shape == (n, 3)
    for name in ("pressure", "number_density", "kind", "surface", "id", "speed"):
        assert mesh.point_data[name].shape == (n,)
    np.testing.assert_array_equal(np.sort(mesh.point_data["id"]), np.arange(n))
    # probes and gauges: a time column and one column per probe/gauge, a row per 5 ms
    rows = list(csv.reader(open(out / "probes.csv")))
    assert rows[0] == ["time", "p_bottom", "p_quarter", "p_half", "p_three_quarters"]
    assert len(rows) - 1 == 11
    gauges = list(csv.reader(open(out / "gauges.csv")))
    assert gauges[0] == ["time", "level_centre"]
    assert abs(float(gauges[-1][1]) - 0.305) < 0.005
    assert json.loads((out / "case.json").read_text())["case"]["name"] == "hydrostatic2d"


def test_run_refuses_a_non_empty_folder(tank_run):
    r = mpsflow("run", "hydrostatic2d", "--out", str(tank_run), "--quiet", check=False)
    assert r.returncode == 2
    assert "not empty" in r.stderr and "--overwrite" in r.stderr
    assert "Traceback" not in r.stderr


def test_bad_key_is_a_clear_error(tmp_path):
    r = mpsflow("run", "hydrostatic2d", "--out", str(tmp_path / "x"), "--set", "time.ned=1", check=False)
    assert r.returncode == 2
    assert "time.ned" in r.stderr and "time.end" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "x").exists()


def test_inspect_reports_without_stepping(tmp_path):
    pic, js = tmp_path / "g.png", tmp_path / "r.json"
    r = mpsflow("inspect", shipped("dambreak2d"), "--set", "columns=10", "--picture", str(pic), "--json", str(js))
    report = json.loads(js.read_text())
    assert report["particles"]["fluid"] == 10 * 20
    assert report["lattice"]["n0_n"] > 0 and report["memory_bytes"] > 0
    assert report["neighbors"]["laplacian"]["max"] >= report["neighbors"]["laplacian"]["min"] > 0
    assert pic.stat().st_size > 10_000
    assert "fluid" in r.stdout


def test_inspect_and_bench_keep_existing_files(tmp_path):
    # Nothing already written is lost: an existing picture or JSON file is replaced only on request.
    pic, js = tmp_path / "g.png", tmp_path / "r.json"
    for p in (pic, js):
        p.write_text("earlier result")
    args = ["inspect", shipped("dambreak2d"), "--set", "columns=10", "--picture", str(pic)]
    r = mpsflow(*args, check=False)
    assert r.returncode == 2 and f"{pic} exists" in r.stderr and "--overwrite" in r.stderr
    r = mpsflow(*args[:-2], "--picture", str(tmp_path / "new.png"), "--json", str(js), check=False)
    assert r.returncode == 2 and f"{js} exists" in r.stderr and not (tmp_path / "new.png").exists()
    r = mpsflow("bench", "--case", "dambreak2d", "--steps", "1", "--json", str(js), check=False)
    assert r.returncode == 2 and f"{js} exists" in r.stderr
    assert pic.read_text() == js.read_text() == "earlier result"
    mpsflow(*args, "--overwrite")
    assert pic.stat().st_size > 10_000


def test_cases_lists_the_shipped_cases():
    r = mpsflow("cases")
    for name in ("hydrostatic2d", "hydrostatic3d", "dambreak2d"):
        assert name in r.stdout


def test_python_api(tmp_path):
    import mpsflow
    s = mpsflow.run(shipped("hydrostatic2d"), tmp_path / "api", overrides=["time.end=0.01"], threads=1)
    assert s["status"] == "completed" and s["steps"] == 20
