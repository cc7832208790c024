"""Blunt bodies in a supersonic stream: the correlations, the bow-shock measure, the scene builder's checks, and
impulsive starts that survive the near-vacuum wake."""
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from benchmarks.common import SCENES
from warpsph.analysis import bow_shock
from warpsph.bodies import Polygon, circle
from warpsph.errors import WarpsphError
from warpsph.exact.shocks import billig_standoff, normal_shock_p_ratio, rayleigh_pitot
from warpsph.run import build_scene
from warpsph.setup import body_in_stream
from warpsph.solver import Solver


def test_billig_and_normal_shock():
    assert billig_standoff(3.0, "cylinder") == pytest.approx(0.386 * math.exp(4.67 / 9.0), rel=1e-15)
    assert billig_standoff(2.0, "sphere") == pytest.approx(0.143 * math.exp(3.24 / 4.0), rel=1e-15)
    # Mach 2, gamma 1.4: p2/p1 = 4.5 (normal-shock tables), pitot 5.640
    assert normal_shock_p_ratio(2.0) == pytest.approx(4.5, rel=1e-15)
    assert rayleigh_pitot(2.0) == pytest.approx(5.6404, rel=1e-4)
    with pytest.raises(ValueError, match="Mach 1.0"):
        billig_standoff(1.0)
    with pytest.raises(ValueError, match="wedge"):
        billig_standoff(2.0, "wedge")


def test_kantrowitz_limit_and_the_default_cascade_width(capsys):
    """The starting limit of a channel (textbook values, gamma = 1.4: A/A* 1.6875 and p0_2/p0_1 0.7209 at Mach
    2; the limit tends to 0.600 as Mach grows), and body_in_stream's default half_width, which keeps the periodic
    row of bodies within three quarters of the blockage it allows: wider at low Mach (a cylinder of radius 0.2
    at Mach 2 in a cross-stream of half-width 0.8 chokes and its bow shock runs upstream:
    docs/decisions/cascade-width.md). A narrower half_width given by hand is used and warned about."""
    from warpsph.exact.shocks import area_ratio, normal_shock_p0_ratio, unstart_open_fraction
    from warpsph.setup import cascade_half_width, frontal_extent
    assert area_ratio(2.0) == pytest.approx(1.6875, rel=1e-12)
    assert normal_shock_p0_ratio(2.0) == pytest.approx(0.72087, rel=1e-4)
    assert unstart_open_fraction(2.0) == pytest.approx(1 / (1.6875 * 0.72087), rel=1e-4)
    assert unstart_open_fraction(1e4) == pytest.approx(0.6, abs=2e-3)
    assert unstart_open_fraction(1.0 + 1e-9) == pytest.approx(1.0, abs=1e-6)
    with pytest.raises(ValueError, match="supersonic"):
        unstart_open_fraction(0.9)
    c = circle((0.0, 0.0), 0.2, n=64)
    assert frontal_extent([c], 2) == pytest.approx(0.4, rel=1e-3)
    from warpsph.bodies import sphere
    assert frontal_extent([sphere((0, 0, 0), 0.1, 3)], 3) == pytest.approx(math.pi * 0.01, rel=0.01)
    for M in (1.5, 2.0, 3.0, 6.0):
        sc = body_in_stream("c", [c], M, 0.05)
        W = sc.domain[1][1]
        blocked = 0.4 / (2 * W)
        assert blocked <= 0.75 * (1 - unstart_open_fraction(M)) + 0.05 / (2 * W), (M, W)
        assert W >= 2.5 * 0.4 - 0.05
    assert cascade_half_width([c], 2, 2.0) == pytest.approx(0.2 / (0.75 * (1 - unstart_open_fraction(2.0))))
    capsys.readouterr()
    body_in_stream("c", [c], 2.0, 0.05, half_width=0.8)
    err = capsys.readouterr().err
    assert "warning: c: half_width = 0.8" in err and "Kantrowitz" in err and "25%" in err
    body_in_stream("c", [c], 2.0, 0.05, half_width=1.5)
    assert "warning" not in capsys.readouterr().err


def _synthetic(mach, radius, x_shock, p0, dx=0.01, jitter=0.0, seed=0, x_lo=-1.0):
    """Fluid on a lattice around a circle of `radius`: free stream upstream of x_shock, the normal shock's p2
    behind it, and p = p0 (1 - 0.3 theta^2) in the layer next to the surface (theta from the stagnation line)."""
    rng = np.random.default_rng(seed)
    gx = np.arange(x_lo, 0.5, dx) + 0.5 * dx
    gy = np.arange(-0.5, 0.5, dx) + 0.5 * dx
    X, Y = np.meshgrid(gx, gy, indexing="ij")
    x = np.column_stack([X.ravel(), Y.ravel()]) + jitter * dx * rng.uniform(-1, 1, (X.size, 2))
    r = np.linalg.norm(x, axis=1)
    keep = r > radius
    x, r = x[keep], r[keep]
    p_inf = 1.0 / 1.4
    p = np.where(x[:, 0] < x_shock, p_inf, normal_shock_p_ratio(mach) * p_inf)
    th = np.arccos(np.clip(-x[:, 0] / r, -1, 1))
    near = r - radius < 2 * dx
    p[near] = p0 * p_inf * (1.0 - 0.3 * th[near] ** 2)
    n = len(x)
    return {"x": x, "p": p, "m": np.full(n, dx * dx), "rho": np.ones(n), "tag": np.zeros(n, dtype=np.int32)}


@pytest.mark.parametrize("jitter", [0.0, 0.3])
def test_bow_shock_measure_finds_the_shock_and_the_nose(jitter):
    R, M = 0.2, 3.0
    x_shock = -R - billig_standoff(M) * R * 1.1
    d = _synthetic(M, R, x_shock, p0=12.0, jitter=jitter)
    out = bow_shock(d, M, R)
    # a step between two particles is located to within their spacing; the nose's p0 from the theta^2 fit
    assert abs(out["standoff"] * R - (-R - x_shock)) < 0.01
    assert out["standoff_error"] == pytest.approx(0.1, abs=0.01 / (billig_standoff(M) * R))
    assert out["nose"] == pytest.approx(12.0, rel=1e-9)
    assert out["spacings"] == pytest.approx(-(x_shock + R) / 0.01, abs=1.0)
    # the spacings are counted in the free stream's spacing, not the compressed layer's: the same answer when the
    # gas behind the shock is 4 times denser (its particles half as far apart)
    d = _synthetic(M, R, x_shock, p0=12.0, jitter=jitter, x_lo=-0.42)  # more shocked gas ahead than free stream
    d["rho"] = np.where(d["x"][:, 0] > x_shock, 4.0, 1.0)
    assert bow_shock(d, M, R)["spacings"] == pytest.approx(-(x_shock + R) / 0.01, abs=1.0)


def test_bow_shock_nose_is_the_stagnation_pressure_of_the_gas_still_moving_to_the_wall():
    """Next to the stagnation point the gas still flows towards the wall, slowing as it nears it: its static
    pressure lies below the wall's, the more the farther out. Built here from the isentropic relations, a layer
    whose stagnation pressure is p0 (1 - 0.3 theta^2) while its Mach number grows from the wall outwards: the nose
    reads p0 from the particles' stagnation pressures, their static pressures' fit reads low."""
    R, M, g, p0 = 0.2, 3.0, 1.4, 12.0
    x_shock = -R - billig_standoff(M) * R * 1.1
    d = _synthetic(M, R, x_shock, p0=p0)
    x = d["x"]
    r = np.linalg.norm(x, axis=1)
    near = r - R < 2 * 0.01
    mach = np.where(near, 0.6 * (r - R) / 0.02, 0.0)
    d["p"] = np.where(near, d["p"] * (1.0 + 0.5 * (g - 1.0) * mach ** 2) ** (-g / (g - 1.0)), d["p"])
    speed = mach * np.sqrt(g * d["p"] / d["rho"])
    d["v"] = -speed[:, None] * x / r[:, None]  # towards the centre
    out = bow_shock(d, M, R, gamma=g)
    assert out["nose"] == pytest.approx(p0, rel=1e-9)
    assert out["nose_static"] < 0.98 * p0
    # at rest the two agree
    d["v"] = np.zeros_like(x)
    d["p"] = _synthetic(M, R, x_shock, p0=p0)["p"]
    out = bow_shock(d, M, R, gamma=g)
    assert out["nose"] == pytest.approx(p0, rel=1e-9) and out["nose_static"] == pytest.approx(p0, rel=1e-9)


def test_bow_shock_measure_reads_the_shock_layers_entropy():
    """The shock layer's entropy on the stagnation line (warpsph.analysis.bow_shock): a layer that holds the normal
    shock's Rankine-Hugoniot state reads its entropy jump, and one whose entropy is 2 % higher (the same pressure,
    a lower density) reads 2 % more; the nose region's lower pressure, at that entropy, changes neither."""
    R, M, g = 0.2, 3.0, 1.4
    x_shock = -R - billig_standoff(M) * R * 1.1
    d = _synthetic(M, R, x_shock, p0=12.0)
    behind = d["x"][:, 0] > x_shock
    jump = normal_shock_p_ratio(M) / ((g + 1) * M * M / ((g - 1) * M * M + 2)) ** g
    for excess in (1.0, 1.02):
        # rho from p at the layer's entropy: p / rho^gamma = excess x the jump x the free stream's (1 / gamma)
        d["rho"] = np.where(behind, (np.maximum(d["p"], 1e-12) / (excess * jump / g)) ** (1.0 / g), 1.0)
        out = bow_shock(d, M, R)
        assert out["entropy_exact"] == pytest.approx(jump, rel=1e-12)
        assert out["entropy"] == pytest.approx(excess * jump, rel=1e-9)


def test_body_in_stream_refuses_bad_input():
    c = circle((0.0, 0.0), 0.2, n=64)
    with pytest.raises(WarpsphError, match="mach = 1 must exceed 1"):
        body_in_stream("s", [c], 1.0, 0.02)
    with pytest.raises(WarpsphError, match="dx = 0.2 puts 2 spacings"):
        body_in_stream("s", [c], 3.0, 0.2)
    with pytest.raises(WarpsphError, match="upstream = 0.01 leaves the body"):
        body_in_stream("s", [c], 3.0, 0.02, upstream=0.01)
    with pytest.raises(WarpsphError, match="half_width = 0.22 leaves the body"):
        body_in_stream("s", [c], 3.0, 0.02, half_width=0.22)
    with pytest.raises(WarpsphError, match="downstream = 0.02 leaves"):
        body_in_stream("s", [c], 3.0, 0.02, downstream=0.02)


def test_cylinder_bad_input_exits_2():
    r = subprocess.run([sys.executable, "-m", "warpsph", "run", os.path.join(SCENES, "cylinder.py"), "-p", "mach=0.9",
                        "--dry-run", "--device", "cpu"], capture_output=True, text=True)
    assert r.returncode == 2 and "warpsph: error: cylinder: mach = 0.9 must exceed 1" in r.stderr


def _run(sc, t_end):
    sc.t_end = t_end
    s = Solver(sc, device="cpu")
    s.advance_to(t_end)
    d = s.particles.to_numpy()
    return s, d


@pytest.mark.slow
@pytest.mark.parametrize("adapt", [False, True])
def test_cylinder_mach3_impulsive_start(adapt):
    """A cylinder started at Mach 3 from rest (the whole domain free stream), default options: it runs past the
    start-up (the near-vacuum wake forms and closes) with the default integrator's leapfrog alone, never falls
    back, keeps every fluid particle out of the body, and the bow shock has detached in front of it."""
    sc = build_scene(os.path.join(SCENES, "cylinder.py"), {"mach": 3.0, "dx": 0.05, "adapt": adapt})
    s, d = _run(sc, 0.4)
    assert s.fallback is None
    f = d["tag"] == 0
    assert d["e"][f].min() > 0 and d["rho"][f].min() > 0
    assert s.stats["penetrations"] == 0
    out = bow_shock(d, 3.0, 0.2)
    # the shock has detached and stands off the nose: at this coarse size and early time (three body diameters
    # of flow) within 40 % of Billig's distance (uniform: +17 %), and the nose pressure within 25 % of pitot's
    # (uniform: +15 %, the start-up's overshoot)
    assert 0.0 < out["standoff"] and abs(out["standoff_error"]) < 0.4 and abs(out["nose_error"]) < 0.25


@pytest.mark.parametrize("adapt", [False, True])
def test_first_fluid_layer_density_at_the_start(adapt):
    """The gas at rest against the cylinder's ghosts (the impulsive start's first state): the first fluid layer's
    summation density within 5 % of the stream's and its h within 5 % of the interior's, with adaptivity (ghosts four
    times finer than the fluid there) as without it (twice). The ghosts count in the number density by their volume
    (the default); counted one each, the adaptive layer's h shrank to 0.56 of the interior's and its density came out
    57 % high, and the Mach 3 nose pressure 8 % low (docs/decisions/ghost-spacing.md)."""
    sc = build_scene(os.path.join(SCENES, "cylinder.py"), {"mach": 3.0, "dx": 0.04, "adapt": adapt, "upstream": 0.3,
                                                           "downstream": 0.3, "half_width": 0.6})
    s = Solver(sc, device="cpu")
    s.initialise()
    d = s.particles.to_numpy()
    r = np.linalg.norm(d["x"], axis=1)
    f = d["tag"] == 0
    first = f & (r < 0.2 + 0.04)
    interior = f & (r > 0.35) & (r < 0.45)
    assert abs(d["rho"][first].mean() - 1.0) < 0.05
    # with adaptivity the strip about the stagnation line enters refined (refined_inlet): compare like with like,
    # particles of one mass (one lattice spacing) at the wall and in the interior
    compared = 0
    for m0 in np.unique(np.round(d["m"][first], 12)):
        at_wall, inside = first & np.isclose(d["m"], m0), interior & np.isclose(d["m"], m0)
        if np.count_nonzero(inside) >= 5:
            assert abs(d["h"][at_wall].mean() / d["h"][inside].mean() - 1.0) < 0.05, m0
            compared += 1
    assert compared >= 1


def test_ghost_h_stays_within_the_layer():
    """A ghost takes the Shepard average of its fluid's h, but never more than half the ghost layer's depth: under a
    near-vacuum wake (gas at rest against the body, then left by an outflow) its kernel must not reach through the
    body to the other side. The cylinder after a Mach 3 impulsive start: fluid next to the body has a larger h
    than the cap, and the ghosts' h stops at it."""
    sc = build_scene(os.path.join(SCENES, "cylinder.py"), {"mach": 3.0, "dx": 0.05})
    s, d = _run(sc, 0.3)
    g, f = d["tag"] == 1, d["tag"] == 0
    depth = float(np.abs(np.asarray(sc.particles["wd"])[np.asarray(sc.particles["tag"]) == 1]).max())
    cap = 0.5 * depth
    assert d["h"][g].max() == pytest.approx(cap, rel=1e-12)  # it binds
    near = f & (np.linalg.norm(d["x"], axis=1) < 0.2 + 0.15)
    assert d["h"][near].max() > 1.1 * cap  # fluid next to the body whose h the ghosts would otherwise take


def test_failure_names_the_body_and_the_rate():
    """A failure report (the message a run that fails stops with) names the step, the particle, the nearest body
    with the particle's distance from it, and the rate of the last evaluation that drove it. The health check's
    record is set by hand for the fluid particle nearest the body: runs of this scene no longer fail."""
    from warpsph.driver import failure
    from warpsph.kernels.integrate import FAIL_E

    sc = build_scene(os.path.join(SCENES, "cylinder.py"), {"mach": 3.0, "dx": 0.05})
    s, d = _run(sc, 0.05)
    f = np.nonzero(d["tag"] == 0)[0]
    dist, _ = sc.walls.query(d["x"][f])
    i = int(f[np.argmin(dist)])
    text = str(failure(s, np.array([1, s.step_count, i, FAIL_E])))
    assert f"simulation failed at step {s.step_count}" in text and f"particle id {int(d['id'][i])}" in text
    spacing = float(np.sqrt(d["m"][i] / d["rho"][i]))
    assert f"{dist.min():.3g} ({dist.min() / spacing:.2g} spacings) from body 'cylinder'" in text
    assert "driven by the" in text and "de/dt = " in text and "neighbours" in text


def test_polygon_body_refuses_too_coarse_a_lattice():
    square = Polygon([(-0.1, -0.1), (0.1, -0.1), (0.1, 0.1), (-0.1, 0.1)], "square")
    with pytest.raises(WarpsphError, match="at least 4 are needed: dx <= 0.05"):
        body_in_stream("square", [square], 2.0, 0.06)


@pytest.mark.slow
def test_readme_own_scene_runs_with_its_defaults():
    """The README's "Your own scene" example is docs/examples/diamond.py (each line of the README's block stands in
    the file), and it runs with its defaults: no fallback, and the front faces' pressure within 3 % of the
    attached oblique shock's."""
    import re

    from tests.conftest import ROOT
    from warpsph.run import load_scene_module

    readme = open(os.path.join(ROOT, "README.md")).read()
    block = re.search(r"### Your own scene.*?```python\n(.*?)```", readme, re.S).group(1)
    path = os.path.join(ROOT, "docs", "examples", "diamond.py")
    text = open(path).read()
    for line in block.splitlines():
        assert line.strip() in text, line
    assert len(text.splitlines()) <= 60
    sc = build_scene(path, {})
    s = Solver(sc, device="cpu")
    s.advance_to(sc.t_end)
    assert s.fallback is None
    out = load_scene_module(path).measure(s.particles.to_numpy())
    assert out["p_face"] == pytest.approx(out["p_exact"], rel=0.03)


def test_a_fallback_from_the_start_is_tvd_rk2_from_the_start_bit_for_bit():
    """The diamond at Mach 4 (tests/mpi/diamond.py): the leapfrog fails at step 18 at the sharp leading edge and
    `auto` redoes the run from step 0 with TVD-RK2. That must be TVD-RK2 from the start, to the last bit: the
    inlet particles made after the redo once inherited the switch memory the failed chunk had left in the slots
    past the restored particles (their alpha reached 0.98 instead of 0.1)."""
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "mpi", "diamond.py")
    out = {}
    for integ in ("auto", "rk2"):
        sc = build_scene(path, {})
        sc.options.integrator = integ
        s = Solver(sc, device="cpu")
        s.advance_to(sc.t_end)
        if integ == "auto":
            assert len(s.fallback_log) == 1 and s.fallback_log[0][1] == 0, s.fallback_log
        d = s.particles.to_numpy()
        o = np.argsort(d["id"])
        out[integ] = {k: d[k][o] for k in ("id", "x", "v", "e", "rho", "h", "alpha", "tag")}
    for k in out["rk2"]:
        assert np.array_equal(out["auto"][k], out["rk2"][k]), k
    inlet = out["auto"]["tag"] == 4
    assert np.all(np.abs(out["auto"]["alpha"][inlet] - sc.options.alpha_min) < 1e-12)


def test_the_velocity_change_limit_carries_the_leapfrog_past_a_sharp_edge():
    """The diamond at Mach 4 (tests/mpi/diamond.py): the particle that meets the sharp leading edge head-on is
    thrown sideways, its velocity changing by 0.94 sound speeds in one step; the leapfrog's closing kick then loses
    more than its internal energy (docs/decisions/velocity-change-limit.md). Without the limit the leapfrog alone
    fails at step 18; with the default limit (dt <= dv_cfl c / |a|, dv_cfl = 0.5) it runs through the start-up."""
    from warpsph.errors import SimulationFailure
    from warpsph.scene import SolverOptions

    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "mpi", "diamond.py")
    assert SolverOptions().dv_cfl == 0.5
    sc = build_scene(path, {"dv_cfl": 0.0, "t_end": 0.04})
    sc.options.integrator = "kdk"
    s = Solver(sc, device="cpu")
    with pytest.raises(SimulationFailure, match="step 18.*non-positive internal energy"):
        s.advance_to(sc.t_end)
    sc = build_scene(path, {"dv_cfl": 0.5, "t_end": 0.04})
    sc.options.integrator = "kdk"
    s = Solver(sc, device="cpu")
    s.advance_to(sc.t_end)
    d = s.particles.to_numpy()
    f = d["tag"] == 0
    assert s.time == pytest.approx(0.04) and s.step_count > 18
    assert d["e"][f].min() > 0.3 * float(sc.particles["e"][0])


def test_dv_cfl_refuses_a_negative_value():
    from warpsph.scene import SolverOptions
    with pytest.raises(WarpsphError, match="dv_cfl=-0.1 must be a number >= 0"):
        SolverOptions(dv_cfl=-0.1).validate()


def test_finite_volume_reference_fluxes_and_a_coarse_bow_shock():
    """benchmarks/fv_cylinder.py, the inviscid reference the bow-shock record holds SPH against: both Riemann
    fluxes are consistent (equal states give the physical flux, in any face frame) and upwind (a supersonic
    state's flux is its own), and on a coarse polar grid (20 x 40 cells) the Mach 3 bow shock detaches to within
    15 % of Billig's stand-off with the nose pressure within 2 % of pitot."""
    from benchmarks import fv_cylinder as fv
    from benchmarks.fv2d import G
    rng = np.random.default_rng(3)
    W = np.array([rng.uniform(0.5, 2.0, 6), rng.uniform(-3, 3, 6), rng.uniform(-3, 3, 6), rng.uniform(0.5, 2.0, 6)])
    r, u, v, p = W
    E = p / (G - 1.0) + 0.5 * r * (u * u + v * v)
    for name, riemann in fv.FLUXES.items():
        for nx, ny in ((1.0, 0.0), (0.6, 0.8), (-0.28, 0.96)):
            un = u * nx + v * ny
            exact = np.array([r * un, r * u * un + p * nx, r * v * un + p * ny, (E + p) * un])
            assert np.allclose(fv._flux(W, W, nx, ny, riemann), exact, rtol=1e-12, atol=1e-12), name
        fast, other = W.copy(), W[:, ::-1].copy()
        fast[1] = 0.1 + np.sqrt(G * fast[3] / fast[0])  # every wave of both states moves right: the left one's flux
        other[1] = 0.1 + np.sqrt(G * other[3] / other[0])
        assert np.allclose(riemann(fast, other), riemann(fast, fast), rtol=1e-12), name
    out, _, _ = fv.solve(3.0, 20, 40, 4.0, [2.5], progress=False)
    _, standoff, nose = out[0]
    assert abs(standoff / billig_standoff(3.0, "cylinder") - 1.0) < 0.15
    assert abs(nose / rayleigh_pitot(3.0, 1.4) - 1.0) < 0.02


def test_finite_volume_sphere_is_axisymmetric_and_detaches_its_bow_shock():
    """The sphere's reference (benchmarks/fv_cylinder.py --body sphere, the meridian plane of an axisymmetric
    flow): its rings' face vectors close on each cell (their sum is (0, the cell's plane area), so that a gas at
    rest feels only its hoop pressure, and stays at rest to round-off; the plane grid's sum to zero), and on a coarse grid (20 x 40 cells) the
    Mach 2 bow shock detaches to within 15 % of Billig's sphere stand-off with the nose pressure within 2 % of
    pitot."""
    from benchmarks import fv_cylinder as fv
    from benchmarks.fv2d import G, _cons
    rest = np.array([1.3, 0.0, 0.0, 0.9])
    U = _cons(np.broadcast_to(rest[:, None, None], (4, 12, 24)).copy())
    for axisym in (True, False):  # the plane grid's faces close too (its arcs integrated, not their chords)
        g = fv.Grid(12, 24, 3.0, axisym=axisym)
        for k, want in ((0, 0.0), (1, g.area if axisym else 0.0)):
            close = (g.Sr[k][1:] - g.Sr[k][:-1]) + (g.St[k][:, 1:] - g.St[k][:, :-1])
            assert np.allclose(close, want, rtol=0.0, atol=1e-15)
        assert np.abs(fv._rate(U, g, rest)).max() < 1e-12
    out, _, _ = fv.solve(2.0, 20, 40, 3.0, [3.0], progress=False, body="sphere")
    _, standoff, nose = out[0]
    assert abs(standoff / billig_standoff(2.0, "sphere") - 1.0) < 0.15
    assert abs(nose / rayleigh_pitot(2.0, G) - 1.0) < 0.02


def test_bow_shock_fidelity_per_particle_interpolates_between_uniform_runs():
    """benchmarks/bow_shock.py's per-particle figure: the uniform particle count at an adaptive run's error is
    log-linear in N between the two uniform runs that bracket it, and a bound (marked) outside them."""
    from benchmarks.bow_shock import per_particle, uniform_particles

    def case(n, err, adapt):
        return {"scene": "cylinder", "mach": 3.0, "dx": 0.02 if adapt else 0.04, "N": n, "adapt": adapt,
                "completed": True, "standoff_error": err, "nose_error": -err}

    cases = [case(1000, 0.08, False), case(4000, 0.04, False), case(16000, 0.02, False)]
    assert uniform_particles(cases, case(0, 0.04, True), "standoff_error") == (pytest.approx(4000.0), "")
    assert uniform_particles(cases, case(0, -0.03, True), "standoff_error") == (pytest.approx(8000.0), "")
    assert uniform_particles(cases, case(0, 0.01, True), "nose_error") == (16000, ">")
    assert uniform_particles(cases, case(0, 0.1, True), "nose_error") == (1000, "<")
    # another Mach number's uniform runs do not count
    assert np.isnan(uniform_particles(cases, dict(case(0, 0.04, True), mach=2.0), "standoff_error")[0])
    rows = per_particle(cases + [case(3000, 0.03, True)]).splitlines()
    assert len(rows) == 3 and "| 8000 | 38 % |" in rows[2]


def test_a_switch_option_refuses_what_is_not_true_or_false():
    """A scene's options set from Python: a switch (capture, prune, fast_math, adapt) given anything but a truth
    value is refused by name."""
    from warpsph.scene import SolverOptions
    with pytest.raises(WarpsphError, match="solver option capture='yes' must be true or false"):
        SolverOptions(capture="yes").validate()
    SolverOptions(capture=False).validate()


def test_sphere_series_reads_the_stream_at_the_start(tmp_path, capsys):
    """`benchmarks/sphere3d.py --series` on a command-line run's snapshots: at t = 0 the stream moves at Mach 2
    everywhere, so the nose band's static pressure is the stream's and its stagnation pressure the stream's
    isentropic one (no shock yet: above pitot), each within 3 % (the band's SPH density next to the ghosts)."""
    from benchmarks.sphere3d import main
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "warpsph", "run", os.path.join(SCENES, "sphere3d.py"), "-p", "dx=0.04",
                        "-p", "adapt=false", "--t-end", "0.01", "--output-dt", "0.01", "--out", str(out), "--quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    capsys.readouterr()
    assert main(["--series", str(out)]) == 0
    rows = [ln.split("|")[1:-1] for ln in capsys.readouterr().out.splitlines() if ln.startswith("| 0.000 |")]
    assert len(rows) == 1
    nose, static = float(rows[0][3]), float(rows[0][4])
    g, M = 1.4, 2.0
    pitot = rayleigh_pitot(M, g)
    assert nose == pytest.approx((1.0 + 0.5 * (g - 1.0) * M * M) ** (g / (g - 1.0)) / pitot, rel=0.03)
    assert static == pytest.approx(1.0 / pitot, rel=0.03)
