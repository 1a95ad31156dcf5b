"""Fuzzing the case pipeline: every mutated case file either runs two steps or is
refused with a CaseError that names the file; nothing else may escape.

Plus plain tests of the pre-flight checks in mpsflow.sanity.
"""
from __future__ import annotations

import copy
import math
import re
from types import SimpleNamespace

import pytest
from hypothesis import HealthCheck, event, given, note, settings, strategies as st

from mpsflow.case import SCHEMA, CaseError, load_case, loads_case
from mpsflow.model import build_model, make_solver
from mpsflow.sanity import check_case

FILE = "fuzz_case.toml"
BASE = {
    "case": {"name": "fuzz", "dimension": 2},
    "particles": {"spacing": 0.02},
    "time": {"end": 0.004, "dt": 0.002, "output_interval": 0.002},
    "output": {"snapshots": False},
    "container": [{"min": [0.0, 0.0], "max": [0.2, 0.3], "open": ["+y"]}],
    "fluid_block": [{"min": [0.02, 0.02], "max": [0.19, 0.15]}],
    "probe": [{"name": "p0", "position": [0.1, 0.04]}],
    "gauge": [{"name": "g0", "position": [0.1]}],
}
ARRAYS = ("container", "fluid_block", "obstacle", "probe", "gauge")


# ---------------------------------------------------------------- TOML out ----
def _str(s: str) -> str:
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _val(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return _str(v)
    if isinstance(v, list):
        return "[" + ", ".join(map(_val, v)) + "]"
    return "{" + ", ".join(f"{_str(k)} = {_val(x)}" for k, x in v.items()) + "}"


def to_toml(data: dict) -> str:
    """TOML text of `data` (keys always quoted, nested tables inline)."""
    lines = [f"{_str(k)} = {_val(v)}" for k, v in data.items()
             if not isinstance(v, dict) and not (isinstance(v, list) and v and all(isinstance(x, dict) for x in v))]
    for k, v in data.items():
        if isinstance(v, dict):
            lines += ["", f"[{_str(k)}]"] + [f"{_str(a)} = {_val(x)}" for a, x in v.items()]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for item in v:
                lines += ["", f"[[{_str(k)}]]"] + [f"{_str(a)} = {_val(x)}" for a, x in item.items()]
    return "\n".join(lines) + "\n"


# -------------------------------------------------------------- strategies ----
NASTY = [0, 0.0, -0.0, -1, -1.0, 1, 2, 3, 1e300, -1e300, 1e-300, 5e-324, 2**63 - 1, -2**63,
         math.nan, math.inf, -math.inf, 0.5, 1e-9, 1e9, 10**12]
scalars = st.one_of(
    st.integers(-2**63, 2**63 - 1), st.integers(-5, 5), st.floats(), st.floats(-1, 1), st.sampled_from(NASTY),
    st.booleans(), st.text(max_size=8),
    st.sampled_from(["=l0", "=2 * l0", "=1 / 0", "=nope", "=", "symmetric", "koshizuka", "jacobi", "vtu",
                     "+y", "-x", "+z", "velocity", "pressure"]))
values = st.recursive(scalars, lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=4), c, max_size=3),
                      max_leaves=6)
vectors = st.lists(st.one_of(st.floats(-0.1, 0.5), st.sampled_from(NASTY)), min_size=1, max_size=4)


def misspell(word: str):
    return st.sampled_from([word.upper(), word[:-1], word + "s", word.replace("_", "-"), word[::-1]])


def section_name(draw) -> str:
    sec = draw(st.sampled_from(list(SCHEMA) + ["parameters"]))
    # (hypothesis favours boundary values, so the rare choices are the middle ones)
    if draw(st.integers(0, 19)) == 7:  # a misspelt or unknown section now and then
        return draw(misspell(sec) | st.text(min_size=1, max_size=6))
    return sec


def key_name(draw, sec: str) -> str:
    k = draw(st.sampled_from(list(SCHEMA.get(sec, {})) or ["a", "depth", "l0"]))
    return draw(misspell(k) | st.text(min_size=1, max_size=6)) if draw(st.integers(0, 19)) == 7 else k


def plausible(field, dim: int):
    """A value of the right type for `field`, near and beyond its allowed range."""
    lo = next((b for b in (field.gt, field.ge) if b is not None), None)
    hi = next((b for b in (field.lt, field.le) if b is not None), None)
    if field.kind == "float":
        a = -1.0 if lo is None else lo
        b = a + 10 if hi is None else hi
        inside = st.floats(a, b, exclude_min=field.gt is not None, exclude_max=field.lt is not None)
        return st.one_of(inside, inside, st.floats(a, b), st.floats(1e-4, 0.1), st.sampled_from(NASTY[:12]))
    if field.kind == "int":
        return st.sampled_from(list(field.choices) or [0]) | st.integers(-1, 8) | st.sampled_from([2**31, 2**40, 2**63 - 1])
    if field.kind == "str":
        return st.sampled_from(list(field.choices) or ["x", "a-b.c", ""]) | st.from_regex(r"[A-Za-z0-9_.-]{1,6}", fullmatch=True)
    if field.kind == "bool":
        return st.booleans()
    if field.kind in ("vec", "hpos"):
        n = dim if field.kind == "vec" else dim - 1
        return st.lists(st.floats(-0.1, 0.5) | st.sampled_from(NASTY), min_size=n, max_size=n) | vectors
    return st.lists(st.sampled_from(list(field.choices)), max_size=3)  # strlist


def paths(data: dict):
    """Every deletable place: (section,), (section, key), (section, i), (section, i, key)."""
    for s, v in data.items():
        yield (s,)
        if isinstance(v, dict):
            yield from ((s, k) for k in v)
        elif isinstance(v, list):
            for i, item in enumerate(v):
                yield (s, i)
                if isinstance(item, dict):
                    yield from ((s, i, k) for k in item)


def table(data: dict, sec: str, draw) -> dict:
    """The table that a key of `sec` goes into (for an array: an existing or a new entry)."""
    if sec in ARRAYS:
        items = data.get(sec)
        if not isinstance(items, list) or not all(isinstance(x, dict) for x in items):
            items = data[sec] = []
        if not items or draw(st.integers(0, 5)) == 3:
            items.append({})
        return items[draw(st.integers(0, len(items) - 1))]
    if not isinstance(data.get(sec), dict):
        data[sec] = {}
    return data[sec]


def dimension(data: dict) -> int:
    d = data.get("case", {}).get("dimension") if isinstance(data.get("case"), dict) else None
    return d if type(d) is int and d in (2, 3) else 2


def box(draw, dim: int):
    if draw(st.integers(0, 2)) != 1:  # inside the container [0, 0.2] x ([0, 0.1] x) [0, 0.3]
        size = [0.2, 0.3] if dim == 2 else [0.2, 0.1, 0.3]
        lo = [s * draw(st.floats(0.1, 0.5)) for s in size]
        return lo, [x + s * draw(st.floats(0.2, 0.45)) for x, s in zip(lo, size)]
    lo = [draw(st.floats(-0.3, 0.5) | st.sampled_from(NASTY)) for _ in range(dim)]
    return lo, [draw(st.floats(-0.3, 1.0) | st.sampled_from(NASTY)) for _ in range(dim)]


def to_3d(data: dict):
    """The base case extruded along a new y axis (z is vertical in 3D)."""
    for sec in ARRAYS:
        for item in data.get(sec, []) if isinstance(data.get(sec), list) else []:
            for k, extra in (("min", 0.0), ("max", 0.1), ("position", 0.05)):
                if isinstance(item, dict) and isinstance(item.get(k), list):
                    item[k] = item[k][:1] + [extra + (0.02 if sec == "fluid_block" and k == "min" else 0)] + item[k][1:]
            if isinstance(item, dict) and item.get("open") == ["+y"]:
                item["open"] = ["+z"]
    table(data, "case", None)["dimension"] = 3


OPS = ["plausible"] * 6 + ["blocks"] * 3 + ["override"] * 2 + ["delete", "set", "dimension", "section"]


def mutate(draw, data: dict) -> list[str]:
    """Apply 1 to 3 random mutations to `data` in place; returns --set overrides."""
    overrides = []
    for _ in range(draw(st.sampled_from([1, 1, 1, 2, 2, 3]))):
        op = draw(st.sampled_from(OPS))
        if op == "delete":
            p = draw(st.sampled_from(list(paths(data))[::-1] or [None]))
            if p:
                parent = data
                for k in p[:-1]:
                    parent = parent[k]
                del parent[p[-1]]
        elif op in ("set", "plausible"):
            sec = section_name(draw)
            key = key_name(draw, sec)
            field = SCHEMA.get(sec, {}).get(key)
            value = draw(plausible(field, dimension(data)) if op == "plausible" and field else values)
            table(data, sec, draw)[key] = value
        elif op == "dimension":
            if draw(st.booleans()) and dimension(data) == 2:
                to_3d(data)
            else:
                table(data, "case", draw)["dimension"] = draw(st.sampled_from([1, 2, 3, 4, "2", 2.0, 0, -3]))
        elif op == "section":
            data[draw(st.text(min_size=1, max_size=8))] = draw(values)
        elif op == "blocks":
            if not isinstance(data.get("fluid_block"), list):
                data["fluid_block"] = []
            for _ in range(draw(st.integers(1, 3))):
                lo, hi = box(draw, dimension(data))
                data["fluid_block"].append({"min": lo, "max": hi})
        else:
            overrides.append(draw(override(dimension(data))))
    return overrides


@st.composite
def override(draw, dim: int):
    """A --set string: mostly well-formed (valid or not as a value), sometimes malformed."""
    sec = section_name(draw)
    key = key_name(draw, sec)
    field = SCHEMA.get(sec, {}).get(key)
    value = _val(draw(plausible(field, dim) if field and draw(st.integers(0, 3)) else values))
    if sec in ARRAYS:
        i = draw(st.integers(-1, 2))
        name = draw(st.sampled_from([f"{sec}.{i}.{key}", f"{sec}[{i}].{key}", f"{sec}.{key}", f"{sec}.0.{key}"]))
    else:
        name = draw(st.sampled_from([f"{sec}.{key}", f"{sec}.{key}", key, f"{sec}.{key}.x"]))
    good = f"{name}={value}"
    return draw(st.sampled_from([good] * 6 + [f" {name} = {value} ", name, f"={value}", f"{name}=",
                                 f"{name}=={value}", f"{name}={value[:len(value) // 2]}"]) | st.text(max_size=12))


# -------------------------------------------------------------------- fuzz ----
@pytest.fixture(autouse=True)
def no_caps(monkeypatch):
    """No caps from the calling environment (the fuzz test sets its own)."""
    monkeypatch.delenv("MPSFLOW_MAX_PARTICLES", raising=False)
    monkeypatch.delenv("MPSFLOW_MAX_CELLS", raising=False)


def test_base_case_runs(tmp_path):
    path = tmp_path / FILE
    path.write_text(to_toml(BASE))
    case = load_case(path)
    est = check_case(case, tmp_path)
    model = build_model(case.raw)
    assert est["particles"]["total"] == len(model.particles.kind)
    solver = make_solver(model, threads=1)
    assert solver.step()["step"] == 1 and solver.step()["step"] == 2


@settings(max_examples=500, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much,
                                 HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzzed_cases_run_or_raise_case_error(tmp_path_factory, monkeypatch, data):
    # a tiny spacing must be refused by check_case, not allocated
    monkeypatch.setenv("MPSFLOW_MAX_PARTICLES", "20000")
    monkeypatch.setenv("MPSFLOW_MAX_CELLS", "200000")
    case_data = copy.deepcopy(BASE)
    if data.draw(st.sampled_from([2, 2, 3, 2])) == 3:  # about a quarter start from the base extruded to 3D
        to_3d(case_data)
    overrides = mutate(data.draw, case_data)
    text = to_toml(case_data)
    folder = tmp_path_factory.getbasetemp() / "fuzz"
    folder.mkdir(exist_ok=True)
    path = folder / FILE
    path.write_text(text)
    note(f"case file:\n{text}\noverrides: {overrides!r}")
    try:
        case = load_case(path, overrides)
        check_case(case, folder)
        model = build_model(case.raw)
        solver = make_solver(model, threads=1)  # no OpenMP spinning on a busy machine
        solver.step()
        solver.step()
        event(f"ran: {case.raw['case']['dimension']}D")
    except CaseError as e:
        assert str(e) and FILE in str(e), f"CaseError without the file name: {e!r}"
        what = (str(e).split(": ") + [""])[1]
        what = ("--set" if what.startswith("--set") else "unknown key" if what.startswith("unknown key")
                else re.sub(r"\[\d+\]", "[i]", what)[:30])
        event("CaseError: " + what)
    except Exception as e:  # anything else is a bug: show the case that caused it
        raise AssertionError(f"{type(e).__name__}: {e}\n--- case file ---\n{text}--- overrides: {overrides!r}") from e


# ------------------------------------------------------------ check_case ----
def _case(**changes):
    """BASE with section__key=value (arrays: section__index__key=value) changes, loaded as tank.toml."""
    d = copy.deepcopy(BASE)
    for dotted, v in changes.items():
        sec, *rest = dotted.split("__")
        t = d.setdefault(sec, {}) if sec not in ARRAYS else d[sec][int(rest.pop(0))]
        t[rest[0]] = v
    return loads_case(to_toml(d), "tank.toml")


def _refused(case, key: str, out=None) -> str:
    with pytest.raises(CaseError) as e:
        check_case(case, out)
    msg = str(e.value)
    assert msg.startswith(f"tank.toml: {key}: "), msg
    return msg


def test_fluid_block_outside_the_container():
    msg = _refused(_case(fluid_block__0__max=[0.25, 0.15]), "fluid_block[0].max")
    assert "[0.25, 0.15]" in msg and "not inside any container" in msg
    _refused(_case(fluid_block__0__min=[0.0, 0.02]), "fluid_block[0].min")  # on the wall itself


def test_probe_outside_the_domain():
    inside = _case(domain__min=[-0.1, -0.1], domain__max=[0.3, 0.2])
    check_case(inside)
    msg = _refused(_case(domain__min=[-0.1, -0.1], domain__max=[0.3, 0.2], probe__0__position=[0.1, 0.25]),
                   "probe[0].position")
    assert "[0.1, 0.25]" in msg and "'p0'" in msg and "<= [0.3, 0.2] ([domain])" in msg


def test_gauge_outside_the_containers():
    msg = _refused(_case(gauge__0__position=[0.21]), "gauge[0].position")
    assert "[0.21]" in msg


def test_spacing_too_small_for_max_particles(monkeypatch):
    monkeypatch.setenv("MPSFLOW_MAX_PARTICLES", "20000")
    c = _case(particles__spacing=0.001, fluid_block__0__min=[0.001, 0.001])
    msg = _refused(c, "particles.spacing")
    assert "0.001" in msg and "MPSFLOW_MAX_PARTICLES = 20000" in msg
    assert re.search(r"estimated 3\.\d+e\+04 particles \(fluid 2\.816e\+04", msg), msg
    monkeypatch.delenv("MPSFLOW_MAX_PARTICLES")
    assert check_case(c)["particles"]["fluid"] == 189 * 149


def test_memory_refused_against_available(monkeypatch):
    monkeypatch.setattr("mpsflow.sanity.available_memory", lambda: 5 * 10**4)
    msg = _refused(_case(), "particles.spacing")
    assert "estimated 192 particles (fluid 63, wall 39, dummy 90)" in msg and "available: 48.8 KiB" in msg


def test_output_interval_shorter_than_dt():
    msg = _refused(_case(time__output_interval=0.001, output__snapshots=True), "time.output_interval")
    assert "0.001" in msg and "time.dt = 0.002" in msg
    check_case(_case(time__output_interval=0.001))  # no snapshots: the interval is unused
    _refused(_case(output__probe_interval=0.001), "output.probe_interval")


def test_too_many_steps_and_unreachable_tolerance():
    _refused(_case(time__end=1e6, time__dt=1e-3), "time.dt")
    _refused(_case(solver__tolerance=1e-300), "solver.tolerance")
    with pytest.raises(CaseError, match=r"tank.toml: solver.max_iterations: expected an integer in \[1, 1000000\]"):
        _case(solver__max_iterations=2**40)  # bounded in the schema: refused on loading


def test_output_size_against_free_disk(tmp_path, monkeypatch):
    monkeypatch.setattr("shutil.disk_usage", lambda p: SimpleNamespace(total=10**9, used=10**9 - 100, free=100))
    msg = _refused(_case(output__snapshots=True), "time.output_interval", out=tmp_path / "new" / "run")
    assert "0.002 gives about" in msg and "free in " + str(tmp_path) in msg
    _refused(_case(output__snapshots=False), "output.probe_interval", out=tmp_path)  # the probe rows alone


def test_container_too_small_for_the_spacing():
    msg = _refused(_case(particles__spacing=0.06, fluid_block__0__min=[0.06, 0.06]), "container[0].max")
    assert "[0.2, 0.3]" in msg and ">= 4*l0 = 0.24" in msg


def test_fluid_block_outside_the_domain():
    msg = _refused(_case(domain__min=[0.05, -0.1], domain__max=[0.3, 1.0]), "fluid_block[0].min")
    assert "domain.min = [0.05, -0.1]" in msg


def test_huge_domain_refused_before_allocating():
    msg = _refused(_case(domain__min=[-1e300, -1e300]), "domain.min")
    assert "neighbour grid has inf cells" in msg
    msg = _refused(_case(mps__dummy_layers=10**9), "mps.dummy_layers")
    assert "dummy_layers = 1000000000" in msg


def test_fluid_block_inside_an_obstacle():
    d = copy.deepcopy(BASE)
    d["obstacle"] = [{"min": [0.0, 0.0], "max": [0.2, 0.2]}]
    _refused(loads_case(to_toml(d), "tank.toml"), "fluid_block[0].min")


def test_shipped_cases_pass():
    from mpsflow.cli import shipped_cases
    for path in shipped_cases().values():
        est = check_case(load_case(path))
        assert est["particles"]["total"] > 0 and est["memory_bytes"] > 0, path


@pytest.mark.parametrize("name", ["hydrostatic2d", "dambreak2d", "hydrostatic3d", "obstacle"])
def test_estimates_match_generated_particles(name):
    from mpsflow.cli import shipped_cases
    if name == "obstacle":  # a solid box on the floor: its wall overlaps the container's (an upper bound)
        d = copy.deepcopy(BASE)
        d["obstacle"] = [{"min": [0.08, 0.0], "max": [0.12, 0.1]}]
        case = loads_case(to_toml(d), "tank.toml")
    else:
        case = load_case(shipped_cases()[name])
    est, model = check_case(case), build_model(case.raw)
    actual = {**model.particles.counts(), "total": len(model.particles.kind)}
    if case.obstacle:  # fluid next to it is dropped, coinciding solid particles deduplicated
        assert all(actual[k] <= est["particles"][k] <= 1.5 * actual[k] for k in actual), (est, actual)
    else:
        assert est["particles"] == actual
    assert model.grid.num_cells <= est["grid_cells"] <= 1.2 * model.grid.num_cells


@pytest.mark.parametrize("expr", ["=(-8)**0.5", "=9**9**9", "=1e308*10", "=ceil(1e400)"])
def test_bad_expression_is_a_case_error(expr):
    with pytest.raises(CaseError, match="time.end"):
        loads_case(to_toml({**BASE, "time": {"end": expr, "dt": 0.002}}), "tank.toml")
