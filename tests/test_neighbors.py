"""Neighbour search: counts on a lattice and on a disordered block, a degenerate grid, particles
leaving the domain."""
import numpy as np
import pytest

from conftest import case_text
from mpsflow import _core
from mpsflow.case import loads_case
from mpsflow.model import build_model, make_solver


def solver_for(body, dim, **kw):
    model = build_model(loads_case(case_text(body, dim, **kw)).raw)
    return model, make_solver(model, threads=2)


@pytest.mark.parametrize("dim, expected", [(2, 12), (3, 32)])
def test_lattice_neighbour_counts(dim, expected):
    """Points of the square/cubic lattice closer than 2.1 l0: 12 in 2D, 32 in 3D."""
    n = 12 if dim == 2 else 8
    hi = ", ".join([str(n * 0.01)] * dim)
    model, s = solver_for(f"[[fluid_block]]\nmin = [{', '.join(['0.0'] * dim)}]\nmax = [{hi}]\n", dim)
    lo, mean, hi_ = s.neighbor_stats(model.params.re_n)
    assert hi_ == expected and 0 < lo < expected and lo <= mean <= hi_


SCANS = {"avx512": "AVX-512", "avx2": "AVX2", "sse": "SSE2"}  # MPSFLOW_SIMD value: the scan's name


def use_scan(monkeypatch, scan):
    """The CPU list build's float scan: AVX-512 or AVX2 where the build has it (its -march), or SSE2."""
    monkeypatch.delenv("MPSFLOW_SIMD", raising=False)
    if scan != "avx512":
        monkeypatch.setenv("MPSFLOW_SIMD", scan)
    if _core.list_scan() != SCANS[scan]:
        pytest.skip(f"built for -march={_core.cpu_arch()!r}: the list build has no {SCANS[scan]} scan")


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("grid", ["compact", "over 2000 cells across"])
@pytest.mark.parametrize("scan", SCANS)
def test_neighbour_list_is_complete_on_a_disordered_block(dim, grid, scan, monkeypatch):
    """The neighbour counts within the list's radius (r_e + skin) of a jittered block, read from
    the candidate lists and from a cell scan, equal a brute-force count: with the CPU's
    single-precision cell scan (compact grid; AVX-512 and SSE2) and with the double-precision one
    (a grid too wide for float positions)."""
    from scipy.spatial import cKDTree
    use_scan(monkeypatch, scan)
    n = 10 if dim == 2 else 6
    hi = ", ".join([str(n * 0.01)] * dim)
    body = f"[[fluid_block]]\nmin = [{', '.join(['0.0'] * dim)}]\nmax = [{hi}]\n"
    if grid != "compact":  # 60 m / (2.4 l0) = 2,500 cells along x
        body += (f"[domain]\nmin = [{', '.join(['-0.1'] * dim)}]\n"
                 f"max = [{', '.join(['60.0'] + ['0.2'] * (dim - 1))}]\n")
    model = build_model(loads_case(case_text(body, dim)).raw)
    k = model.particles.kind
    pos = model.particles.pos + np.random.default_rng(1).uniform(-0.3, 0.3, model.particles.pos.shape) * 0.01
    pos[:, dim:] = 0.0
    state = {"pos": pos, "vel": np.zeros_like(pos), "pressure": np.zeros(len(k)), "kind": k,
             "id": np.arange(len(k), dtype=np.int32)}
    s = make_solver(model, threads=2, state=state)
    re = (model.params.re_n + model.params.skin) * (1 - 1e-9)  # the list's own radius (without: the skin hides gaps)
    counts = np.array([len(c) - 1 for c in cKDTree(pos).query_ball_point(pos, re * (1 - 1e-12))])
    expected = (counts.min(), pytest.approx(counts.mean(), rel=1e-12), counts.max())
    assert s.neighbor_stats(re, from_list=True) == expected
    assert s.neighbor_stats(re) == expected


@pytest.mark.parametrize("scan", ["avx512", "avx2"])
def test_wide_scans_give_the_same_run_as_sse(scan, monkeypatch):
    """The AVX-512 and AVX2 float scans fill the lists in the SSE2 scan's order: a 3D dam break
    binned at every step ends bitwise the same (positions and pressures)."""
    body = ("[[container]]\nname = \"tank\"\nmin = [0.0, 0.0, 0.0]\nmax = [0.3, 0.1, 0.2]\nopen = [\"+z\"]\n"
            "[[fluid_block]]\nmin = [0.01, 0.01, 0.01]\nmax = [0.1, 0.09, 0.12]\n")
    runs = []
    for name in (scan, "sse"):
        use_scan(monkeypatch, name)
        model, s = solver_for(body, 3, dt=1e-3)
        for _ in range(8):
            s.request_rebin()
            s.step()
        assert s.binnings() >= 9
        runs.append((s.positions(), s.pressures()))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


def test_degenerate_grid_is_refused():
    with pytest.raises(ValueError, match="degenerate"):
        _core.Grid((0.0, 0.0, 0.0), 0.0, 10, 10, 1, 2)
    with pytest.raises(ValueError, match="too many cells"):
        _core.Grid((0.0, 0.0, 0.0), 1e-3, 100_000, 100_000, 1, 2)


def test_particles_leaving_the_domain_are_removed_and_counted():
    """A free-falling block in a domain whose floor it crosses: leavers are
    removed, counted, and the others keep falling undisturbed."""
    body = ("[[fluid_block]]\nmin = [0.0, 0.1]\nmax = [0.1, 0.2]\n"
            "[domain]\nmin = [-0.2, 0.0]\nmax = [0.3, 0.3]\n")
    model, s = solver_for(body, 2, end=0.16, dt=1e-3)
    n = len(model.particles.kind)
    while s.info()["time"] < 0.16 - 1e-9:
        info = s.step()
    removed, active = info["removed"], info["active"]
    assert removed > 0 and active > 0 and removed + active == n
    ids = s.ids()
    assert len(np.unique(ids)) == active
    pos = s.positions()
    assert pos[:, 1].min() >= 0.0 and np.all(np.isfinite(pos))
    # the survivors fell freely (no walls, no pressure below them): y dropped by g t^2 / 2 at most
    assert np.all(pos[:, 1] >= 0.1 - 0.5 * 9.81 * 0.16 ** 2 - 1e-3)


def test_number_density_of_a_packing_denser_than_the_exact_lists_hold():
    """The exact lists' slots start at 64 neighbours: a 3D block packed at 0.72 l0 has 92 neighbours
    within r_e (no distance at r_e itself), so the number-density pass overflows them and is redone with larger slots. n then
    equals the brute-force sum of the weight r_e/(0.85 r + 0.15 r_e) - 1 (kernel.hpp) over every
    particle within r_e."""
    from scipy.spatial import cKDTree
    body = "[[fluid_block]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.1, 0.1, 0.1]\n"
    model = build_model(loads_case(case_text(body, 3)).raw)
    k = model.particles.kind
    pos = model.particles.pos * 0.72 + 0.015  # denser, still inside the domain
    state = {"pos": pos, "vel": np.zeros_like(pos), "pressure": np.zeros(len(k)), "kind": k,
             "id": np.arange(len(k), dtype=np.int32)}
    s = make_solver(model, threads=2, state=state)
    re = model.params.re_n
    tree = cKDTree(pos)
    expected = np.zeros(len(k))
    for i, js in enumerate(tree.query_ball_point(pos, re)):
        r = np.linalg.norm(pos[js] - pos[i], axis=1)
        r = r[r > 0]
        expected[i] = np.sum(re / (0.85 * r + 0.15 * re) - 1)
    assert max(len(js) for js in tree.query_ball_point(pos, re)) - 1 > 64
    order = np.argsort(s.ids())
    np.testing.assert_allclose(s.number_densities()[order], expected, rtol=1e-12)
    # the exact lists the later stages read are complete: the Laplacian of a spike at one
    # particle reaches each of its neighbours within r_e,lap and sums to zero
    ids = s.ids()
    centre = int(np.argmin(np.linalg.norm(pos - pos.mean(axis=0), axis=1)))
    spike = (ids == centre).astype(float)
    lap, _, _ = s.evaluate_operators(spike, np.zeros((len(k), 3)), np.zeros(len(k)))
    near = tree.query_ball_point(pos[centre], model.params.re_lap)
    assert np.count_nonzero(lap) == len(near) > 65
    assert abs(lap.sum()) < 1e-12 * np.abs(lap).max()
