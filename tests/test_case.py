"""Tests for mpsflow.case: TOML case files, defaults, validation messages, --set overrides."""
import json
import re
from pathlib import Path

import pytest

from mpsflow import case as C

ROOT = Path(__file__).resolve().parents[1]

BASE = """\
[case]
name = "tank"
dimension = 2

[particles]
spacing = 0.01

[time]
end = 1.0
dt = 0.001

[[container]]
min = [0, 0]
max = [0.4, 0.6]
open = ["+y"]

[[fluid_block]]
min = [0.01, 0.01]
max = [0.39, 0.41]

[[probe]]
name = "bottom"
position = [0.2, 0.02]

[[gauge]]
name = "mid"
position = [0.2]
"""

BASE_3D = """\
[case]
name = "box3"
dimension = 3
[particles]
spacing = 0.02
[time]
end = 0.5
dt = 0.001
courant = 0.2
[[container]]
min = [0, 0, 0]
max = [1, 0.5, 0.6]
open = ["+z"]
[[fluid_block]]
min = [0.02, 0.02, 0.02]
max = [0.3, 0.48, 0.3]
[[gauge]]
name = "g1"
position = [0.5, 0.25]
bottom = 0.0
top = 0.6
"""


def write(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def error(tmp_path, text, overrides=(), name="case.toml"):
    with pytest.raises(C.CaseError) as info:
        C.load_case(write(tmp_path, text, name), overrides)
    return str(info.value)


# ------------------------------------------------------------- valid cases --
def test_valid_case_fills_defaults(tmp_path):
    case = C.load_case(write(tmp_path, BASE))
    assert case.source == tmp_path / "case.toml"
    assert case.case.name == case.name == "tank" and case.dimension == 2
    assert case.case.description == ""
    assert case.fluid.density == 1000.0 and case.fluid.viscosity == 1.01e-6
    assert case.fluid.gravity == (0.0, -9.81)
    assert case.particles.spacing == case.spacing == 0.01
    assert case.time.courant is None and case.time.output_interval == pytest.approx(1.0 / 20)
    m = case.mps
    assert (m.re_number_density, m.re_laplacian, m.gamma) == (2.1, 2.1, 0.01)
    assert (m.surface_beta_low, m.surface_beta_high, m.surface_alpha) == (0.80, 0.97, 0.9)
    assert m.gradient == "symmetric" and m.clip_negative_pressure is True
    assert m.compressibility == 0.45e-9 and m.dummy_layers is None
    assert (m.collision_distance, m.collision_restitution) == (0.5, 0.2)
    assert (case.solver.tolerance, case.solver.max_iterations, case.solver.preconditioner) == (1e-8, 2000, "multigrid")
    assert case.domain.min is None and case.domain.max is None
    assert case.output.fields == ("velocity", "pressure", "number_density", "kind", "surface", "id")
    assert case.output.format == "vtu" and case.output.snapshots is True
    (box,) = case.container
    assert box.min == (0.0, 0.0) and box.max == (0.4, 0.6) and box.open == ("+y",) and box.name is None
    assert all(isinstance(x, float) for x in box.min)  # whole numbers became floats
    assert case.fluid_blocks[0].max == (0.39, 0.41) and case.obstacle == ()
    assert case.probe[0].position == (0.2, 0.02)
    assert case.gauge[0].position == (0.2,) and case.gauge[0].bottom is None and case.gauge[0].top is None


def test_raw_is_complete_and_json_serialisable(tmp_path):
    case = C.load_case(write(tmp_path, BASE))
    raw = json.loads(json.dumps(case.raw))
    assert raw == case.raw == case.to_dict()
    for sec, fields in C.SCHEMA.items():
        items = raw[sec] if sec in C.ARRAY_SECTIONS else [raw[sec]]
        for item in items:
            assert set(item) == set(fields)
    assert raw["fluid"]["gravity"] == [0.0, -9.81] and raw["time"]["output_interval"] == 0.05
    d = case.to_dict()
    d["time"]["end"] = 99
    assert case.raw["time"]["end"] == 1.0  # to_dict is a copy
    # the raw dict is itself a valid case that reloads to the same values
    text = json.dumps({s: v for s, v in raw.items()})
    assert C.loads_case(_to_toml(json.loads(text))).time == case.time


def _to_toml(raw):
    """Tiny TOML writer for the round-trip test (drops None values)."""
    lines = []
    for sec, val in raw.items():
        for item in (val if isinstance(val, list) else [val]):
            lines.append(f"[[{sec}]]" if isinstance(val, list) else f"[{sec}]")
            lines += [f"{k} = {json.dumps(v)}" for k, v in item.items() if v is not None]
    return "\n".join(lines)


def test_valid_3d_case(tmp_path):
    case = C.load_case(write(tmp_path, BASE_3D))
    assert case.fluid.gravity == (0.0, 0.0, -9.81)
    assert case.time.courant == 0.2
    assert case.container[0].open == ("+z",)
    assert case.gauge[0].position == (0.5, 0.25) and (case.gauge[0].bottom, case.gauge[0].top) == (0.0, 0.6)


def test_optional_keys_and_names(tmp_path):
    text = BASE + """
[mps]
dummy_layers = 3
gradient = "koshizuka"
[domain]
min = [-0.1, -0.1]
max = [0.5, 0.7]
[[obstacle]]
name = "step"
min = [0.3, 0]
max = [0.4, 0.05]
"""
    case = C.load_case(write(tmp_path, text))
    assert case.mps.dummy_layers == 3 and case.mps.gradient == "koshizuka"
    assert case.domain.min == (-0.1, -0.1) and case.obstacles[0].name == "step"


# ------------------------------------------------------------------ errors --
ERRORS = {
    # id: (file text, overrides, substrings that must all appear)
    "unknown key": (BASE.replace("end = 1.0", "ned = 1.0"), [],
                    ["case.toml:9:", "unknown key 'time.ned'", "did you mean 'time.end'?", "dt"]),
    "key in wrong section": (BASE + "\n[mps]\ndt = 0.1\n", [],
                             ["unknown key 'mps.dt'", "did you mean 'time.dt'?"]),
    "unknown section": (BASE + "\n[fluids]\ndensity = 1\n", [],
                        ["case.toml:", "unknown key 'fluids'", "did you mean 'fluid'?", "valid sections"]),
    "wrong type": (BASE.replace("end = 1.0", 'end = "abc"'), [],
                   ["case.toml:9:", "time.end", "expected a number > 0", "got 'abc'"]),
    "bool is not a number": (BASE.replace("dt = 0.001", "dt = true"), [],
                             ["case.toml:10:", "time.dt", "expected a number > 0", "got true"]),
    "float for int": (BASE + "\n[solver]\nmax_iterations = 10.5\n", [],
                      ["solver.max_iterations", "expected an integer in [1, 1000000]", "got 10.5"]),
    "int beyond the core's int": (BASE + "\n[solver]\npreconditioner_block = 2147483648\n", [],
                                  ["solver.preconditioner_block", "expected an integer in [1, 1000000]",
                                   "got 2147483648"]),
    "out of range": (BASE + "\n[mps]\ngamma = 2\n", [],
                     ["case.toml:30:", "mps.gamma", "in [0, 1]", "got 2"]),
    "open interval": (BASE + "\n[mps]\ncollision_distance = 1.0\n", [],
                      ["mps.collision_distance", "in [0, 1)", "got 1.0"]),
    "bad choice": (BASE + '\n[mps]\ngradient = "central"\n', [],
                   ["mps.gradient", "one of 'symmetric', 'koshizuka'", "got 'central'"]),
    "bad dimension": (BASE.replace("dimension = 2", "dimension = 4"), [],
                      ["case.toml:3:", "case.dimension", "one of 2, 3", "got 4"]),
    "bad name": (BASE.replace('name = "tank"', 'name = "my tank"'), [],
                 ["case.name", "[A-Za-z0-9_.-]+", "got 'my tank'"]),
    "missing required": (BASE.replace("spacing = 0.01\n", ""), [],
                         ["case.toml:5:", "missing required key 'particles.spacing'", "a number > 0"]),
    "missing section": (BASE.replace("[time]\nend = 1.0\ndt = 0.001\n", ""), [],
                        ["missing required key 'time.end'"]),
    "missing in array item": (BASE + "\n[[obstacle]]\nmin = [0, 0]\n", [],
                              ["case.toml:29:", "missing required key 'obstacle[0].max'", "2 numbers"]),
    "beta high <= low": (BASE + "\n[mps]\nsurface_beta_low = 0.9\nsurface_beta_high = 0.9\n", [],
                         ["mps.surface_beta_high", "must be > mps.surface_beta_low = 0.9", "got 0.9"]),
    "dt > end": (BASE.replace("dt = 0.001", "dt = 2"), [],
                 ["case.toml:10:", "time.dt", "must be <= time.end = 1.0", "got 2.0"]),
    "fluid max <= min": (BASE + "\n[[fluid_block]]\nmin = [0.1, 0.1]\nmax = [0.2, 0.1]\n", [],
                         ["case.toml:31:", "fluid_block[1].max", "must be > min = [0.1, 0.1]", "got [0.2, 0.1]"]),
    "fluid block thinner than l0": (BASE + "\n[[fluid_block]]\nmin = [0.1, 0.1]\nmax = [0.2, 0.105]\n", [],
                                    ["fluid_block[1].max", ">= l0 = 0.01", "[0.1, 0.005]"]),
    "container max <= min": (BASE.replace("max = [0.4, 0.6]", "max = [0.4, -0.6]"), [],
                             ["case.toml:14:", "container[0].max", "must be > min"]),
    "container thinner than 2 l0": (BASE.replace("max = [0.4, 0.6]", "max = [0.015, 0.6]"), [],
                                    ["container[0].max", ">= 2*l0 = 0.02"]),
    "domain max <= min": (BASE + "\n[domain]\nmin = [0, 0]\nmax = [1, 0]\n", [],
                          ["domain.max", "must be > min"]),
    "vector of wrong length": (BASE.replace("min = [0.01, 0.01]", "min = [0.01, 0.01, 0.01]"), [],
                               ["case.toml:18:", "fluid_block[0].min", "a list of 2 numbers (dimension = 2)",
                                "got [0.01, 0.01, 0.01]"]),
    "vector of strings": (BASE.replace("position = [0.2, 0.02]", 'position = ["a", 0.02]'), [],
                          ["probe[0].position", "a list of 2 numbers", "got ['a', 0.02]"]),
    "gauge position length": (BASE.replace("position = [0.2]", "position = [0.2, 0.1]"), [],
                              ["gauge[0].position", "a list of 1 number", "got [0.2, 0.1]"]),
    "3D face in 2D": (BASE.replace('open = ["+y"]', 'open = ["+z"]'), [],
                      ["container[0].open", "'-x', '+x', '-y', '+y'", "got ['+z']"]),
    "bad output field": (BASE + '\n[output]\nfields = ["velocity", "speed"]\n', [],
                         ["output.fields", "'number_density'", "got ['velocity', 'speed']"]),
    "table instead of array": (BASE.replace("[[container]]", "[container]"), [],
                               ["case.toml:12:", "'container' must be an array of tables", "[[container]]"]),
    "no fluid block": (BASE.replace("[[fluid_block]]\nmin = [0.01, 0.01]\nmax = [0.39, 0.41]\n", ""), [],
                       ["at least one fluid block is required"]),
    "probe outside": (BASE.replace("position = [0.2, 0.02]", "position = [0.2, 0.7]"), [],
                      ["case.toml:23:", "probe[0] 'bottom'", "position [0.2, 0.7]", "y in [-0.02, 0.62]"]),
    "gauge outside": (BASE.replace("position = [0.2]", "position = [-1]"), [],
                      ["gauge[0] 'mid'", "x in [-0.02, 0.42]"]),
    "duplicate probe": (BASE + '\n[[probe]]\nname = "bottom"\nposition = [0.1, 0.1]\n', [],
                        ["case.toml:30:", "probe[1].name", "unique", "probe[0]"]),
    "gauge top <= bottom": (BASE + "bottom = 0.5\ntop = 0.1\n", [],
                            ["gauge[0].top", "must be > bottom = 0.5", "got 0.1"]),
    "set without =": (BASE, ["time.end"], ["case.toml", "--set 'time.end'", "KEY=VALUE"]),
    "set unknown key": (BASE, ["time.ned=1"], ["--set 'time.ned=1'", "unknown key 'time.ned'",
                                               "did you mean 'time.end'?", "output_interval"]),
    "set unknown section": (BASE, ["tme.end=1"], ["--set 'tme.end=1'", "did you mean 'time'?"]),
    "set bad index": (BASE, ["fluid_block.1.max=[1,1]"], ["--set", "no fluid_block[1]", "1 [[fluid_block]] entry"]),
    "set into empty array": (BASE, ["obstacle.0.max=[1,1]"], ["--set", "no obstacle[0]", "0 [[obstacle]] entries",
                                                              "cannot add"]),
    "set missing index": (BASE, ["fluid_block.max=[1,1]"], ["--set", "fluid_block.INDEX.KEY"]),
    "set too deep": (BASE, ["time.end.x=1"], ["--set", "SECTION.KEY"]),
    "set bad value": (BASE, ["time.end=abc"], ["case.toml: --set 'time.end=abc'", "time.end",
                                                "expected a number > 0", "got 'abc'"]),
    "set bad vector": (BASE, ["fluid.gravity=[0,-9.81,0]"], ["--set", "fluid.gravity", "2 numbers"]),
    "set moves probe outside": (BASE, ["probe.0.position=[5,0]"], ["--set 'probe.0.position=[5,0]'",
                                                                   "probe[0] 'bottom'", "outside"]),
}


@pytest.mark.parametrize("text,overrides,expected", ERRORS.values(), ids=ERRORS.keys())
def test_errors_name_file_key_and_allowed(tmp_path, text, overrides, expected):
    msg = error(tmp_path, text, overrides, name="case.toml")
    assert "case.toml" in msg
    for part in expected:
        assert part in msg, f"{part!r} not in {msg!r}"
    assert len(msg.splitlines()) <= 3


def test_error_file_name_is_the_given_path(tmp_path):
    msg = error(tmp_path, BASE.replace("end = 1.0", "end = -1"), name="dam_break.toml")
    assert msg.startswith(str(tmp_path / "dam_break.toml") + ":9: time.end")


def test_toml_syntax_error_has_line(tmp_path):
    msg = error(tmp_path, BASE.replace("dt = 0.001", "dt = = 0.001"))
    assert re.search(r"case\.toml:10: TOML syntax error: .*line 10", msg), msg


def test_unreadable_file(tmp_path):
    with pytest.raises(C.CaseError, match="missing.toml: cannot read case file"):
        C.load_case(tmp_path / "missing.toml")


def test_error_line_in_second_array_item(tmp_path):
    text = BASE + "\n[[fluid_block]]\nname = \"b\"\nmin = [0.1, 0.1]\nmax = 5\n"
    msg = error(tmp_path, text)
    assert msg.startswith(str(tmp_path / "case.toml") + ":32: fluid_block[1].max: expected a list of 2")


# --------------------------------------------------------------- overrides --
def test_override_scalars(tmp_path):
    path = write(tmp_path, BASE)
    case = C.load_case(path, ["time.end=0.5", "particles.spacing=0.005", "mps.gradient=koshizuka",
                              "mps.clip_negative_pressure=false", "solver.max_iterations=50",
                              'case.description="a b"', "case.name=other"])
    assert case.time.end == 0.5 and case.time.output_interval == 0.025  # derived default follows
    assert case.particles.spacing == 0.005 and case.mps.gradient == "koshizuka"
    assert case.mps.clip_negative_pressure is False and case.solver.max_iterations == 50
    assert case.case.description == "a b" and case.name == "other"
    assert case.raw["time"]["end"] == 0.5


def test_override_vectors_and_new_sections(tmp_path):
    case = C.load_case(write(tmp_path, BASE), ["fluid.gravity=[0,-1.62]", "domain.min=[-1, -1]",
                                               "output.fields=['pressure']"])
    assert case.fluid.gravity == (0.0, -1.62) and case.domain.min == (-1.0, -1.0)
    assert case.output.fields == ("pressure",)


def test_override_array_entries(tmp_path):
    case = C.load_case(write(tmp_path, BASE), ["fluid_block.0.max=[0.2,0.3]", "container[0].open=[]",
                                               "probe.0.name=p0", "gauge.0.top=0.5"])
    assert case.fluid_block[0].max == (0.2, 0.3) and case.fluid_block[0].min == (0.01, 0.01)
    assert case.container[0].open == () and case.probe[0].name == "p0" and case.gauge[0].top == 0.5


def test_override_string_keys_keep_the_text(tmp_path):
    case = C.load_case(write(tmp_path, BASE), ["case.name=2024", "probe.0.name=1.5", "case.description=x = y"])
    assert case.name == "2024" and case.probe[0].name == "1.5" and case.case.description == "x = y"


def test_later_override_wins_and_value_whitespace(tmp_path):
    case = C.load_case(write(tmp_path, BASE), ["time.end=0.5", " time.end = 0.25 "])
    assert case.time.end == 0.25


# -------------------------------------------------------------------- docs --
DOC = ROOT / "docs" / "case-format.md"


def test_docs_list_every_key():
    text = DOC.read_text()
    for sec, fields in C.SCHEMA.items():
        head = f"[[{sec}]]" if sec in C.ARRAY_SECTIONS else f"[{sec}]"
        assert f"### `{head}`" in text, head
        table = text.split(f"### `{head}`", 1)[1].split("###", 1)[0]
        for key in fields:
            assert f"| `{key}` |" in table, f"{sec}.{key} missing from {DOC}"


def test_docs_tables_are_current():
    assert C.schema_markdown() in DOC.read_text(), (
        "docs/case-format.md is out of date: paste the output of `python -m mpsflow.case` "
        "between the SCHEMA markers")


def test_docs_example_loads(tmp_path):
    example = re.search(r"```toml\n(.*?)```", DOC.read_text(), re.S)[1]
    case = C.load_case(write(tmp_path, example, "hydrostatic.toml"))
    assert case.container[0].max == (0.4, 0.6) and case.container[0].open == ("+y",)
    assert case.fluid_block[0].min == (0.01, 0.01) and case.fluid_block[0].max == (0.39, 0.41)
    assert case.particles.spacing == 0.01


def test_schema_markdown_has_all_columns():
    md = C.schema_markdown()
    assert "| key | type | default | allowed | unit | meaning |" in md
    assert "| `dt` | float | **required** | > 0 | s |" in md
    assert '| `gradient` | string | `"symmetric"` | `"symmetric"`, `"koshizuka"` |' in md
