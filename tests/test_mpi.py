"""Runs on several ranks (`mpirun -n R warpsph run ...`, warpsph.mpi and warpsph.domains) against one process.

The R-rank answer is the one-process answer to round-off: the ranks sum a particle's neighbours in another
order, so equality is to 1e-10 relative (float64, 100 steps and more, matched by id; where a scene's own
arithmetic amplifies round-off more, as next to a wall, to ten times what reordering one process's particles
moves), and the totals are conserved to round-off as on one process. Oversubscribed on the 2-core CI machine (3 ranks run too).
"""
import importlib.util
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from warpsph import io
from warpsph.domains import Decomposition
from warpsph.errors import WarpsphError
from warpsph.mpi import SIZE_VARS

from tests.mi_helpers import shuffle_particles

HERE = os.path.dirname(os.path.abspath(__file__))
MPIEXEC = shutil.which("mpiexec") or shutil.which("mpirun")
HAVE_MPI = MPIEXEC is not None and importlib.util.find_spec("mpi4py") is not None
needs_mpi = pytest.mark.skipif(not HAVE_MPI, reason="the MPI extra is not installed (pip install -e '.[mpi]')")
STATE = ("x", "v", "rho", "e", "p", "h")


def _env():
    env = {k: v for k, v in os.environ.items() if k not in SIZE_VARS and not k.startswith(("PMI_", "OMPI_"))}
    return env


def run(args, ranks, out, expect=0):
    cmd = ([MPIEXEC, "-n", str(ranks)] if ranks > 1 else []) + [sys.executable, "-m", "warpsph", "run"] + \
        [str(a) for a in args] + ["--out", str(out), "--overwrite", "--quiet"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=_env())
    assert r.returncode == expect, f"{' '.join(cmd)}: rc {r.returncode}\n{r.stderr[-3000:]}"
    return r


def by_id(path):
    d = io.load(path)
    o = np.argsort(d["id"], kind="stable")
    return {k: (np.asarray(v)[o] if k != "attrs" else v) for k, v in d.items()}


def rel_diff(a, b, fields=STATE):
    assert np.array_equal(a["id"], b["id"]), "the runs hold different particles"
    return {k: float(np.max(np.abs(a[k] - b[k])) / max(np.max(np.abs(a[k])), 1e-300)) for k in fields}


def totals(d):
    f = d["tag"] == 0
    m, v, e = d["m"][f], d["v"][f], d["e"][f]
    return np.array([m.sum(), *(m[:, None] * v).sum(axis=0), (m * (e + 0.5 * (v * v).sum(axis=1))).sum()])


def snaps(out, name):
    """The snapshots of a run (not the ranks' parts of them)."""
    from warpsph.run import SNAPSHOT
    return sorted(p for p in os.listdir(out) if p.startswith(name + "_") and SNAPSHOT.match(p))


def reordered_diff(name, params, t_end):
    """How far one process's answer moves when its particles are given in another order (the summation order
    changes, as between decompositions): the round-off floor a scene's own arithmetic sets."""
    from warpsph.run import build_scene
    from warpsph.solver import Solver
    out = []
    for seed in (None, 1):
        sc = build_scene(name, dict(params))
        shuffle_particles(sc.particles, seed)
        s = Solver(sc, device="cpu")
        s.initialise()
        s.advance_to(t_end)
        d = s.particles.to_numpy()
        o = np.argsort(d["id"])
        out.append({k: d[k][o] for k in ("id",) + STATE})
    return max(rel_diff(out[0], out[1]).values())


CASES = {
    # scene, parameters, t_end (100+ steps), closed (the totals are conserved), bound (None: 10 x the scene's
    # own reordering floor, for a scene whose arithmetic amplifies round-off beyond 1e-10)
    "sedov": ("sedov", {"n": 40}, 0.032, True, 1e-10),
    "sod 2D": ("shock_tube", {"dim": 2, "nx": 100}, 0.15, False, 1e-10),
    # the reflected shock next to the wall: reordering one process moves v by 1e-9
    "wall shock 2D": ("wall_shock", {"dim": 2, "nx": 60}, 0.3, False, None),
    # walls, an inlet and an outlet (particles made on every rank, each keeping its own): reordering one
    # process moves the state by 2e-8 to 1.4e-6 here (the growth of round-off is chaotic: changes of the code at
    # round-off, such as the order of the neighbour lists, moved it over that range)
    "compression corner": ("compression_corner", {"dx": 0.05}, 0.33, False, None),
    # driven layers laid down afresh on every rank, each keeping its own (the double Mach reflection)
    "double Mach reflection": ("double_mach", {"ny": 20}, 0.035, False, 1e-10),
    # the h envelope's passes, each reading the halo's envelope of the pass before (the airfoil)
    "biconvex airfoil": ("biconvex_airfoil", {"dx": 0.05}, 0.5, False, None),
}


@needs_mpi
@pytest.mark.parametrize("case", sorted(CASES))
def test_ranks_give_the_one_process_answer(case, tmp_path):
    name, params, t_end, closed, bound = CASES[case]
    args = [name, "--t-end", t_end] + [a for k, v in params.items() for a in ("-p", f"{k}={v}")]
    run(args, 1, tmp_path / "r1")
    one = by_id(tmp_path / "r1" / snaps(tmp_path / "r1", name)[-1])
    assert one["attrs"]["step"] >= 100
    if bound is None:
        floor = reordered_diff(name, params, t_end)
        assert 0 < floor < 1e-5, floor
        bound = 10 * floor
    for ranks in (2, 3):
        out = tmp_path / f"r{ranks}"
        run(args, ranks, out)
        files = snaps(out, name)
        last = by_id(out / files[-1])
        assert last["attrs"]["step"] == one["attrs"]["step"] and last["attrs"]["ranks"] == ranks
        diff = rel_diff(one, last)
        assert max(diff.values()) < bound, (ranks, diff, bound)
        first = by_id(out / files[0])
        t0, t1 = totals(first), totals(last)
        # the same mass as one process (an open scene's changes by its flux), and conserved where closed
        assert abs(t1[0] - totals(one)[0]) <= 1e-13 * t1[0]
        if closed:
            assert abs(t1[0] - t0[0]) <= 1e-13 * t0[0]
            scale = max(np.sqrt(t0[0] * t0[-1]), 1e-300)
            assert np.all(np.abs(t1[1:-1] - t0[1:-1]) <= 1e-12 * scale), (t0, t1)
            assert abs(t1[-1] - t0[-1]) <= 1e-12 * abs(t0[-1])


@needs_mpi
def test_3d_on_ranks_gives_the_one_process_answer(tmp_path):
    """Sedov's periodic 3D box on 2 ranks (the 3D cells, curve and halo), 17 steps: within 10 x what reordering
    one process's particles moves (7.7e-7 here: the lattice's blast is sensitive to the summation order)."""
    params = {"dim": 3, "n": 16}
    args = ["sedov", "--t-end", "0.01"] + [a for k, v in params.items() for a in ("-p", f"{k}={v}")]
    run(args, 1, tmp_path / "r1")
    run(args, 2, tmp_path / "r2")
    floor = reordered_diff("sedov", params, 0.01)
    assert 0 < floor < 1e-5, floor
    one, two = by_id(tmp_path / "r1" / "sedov_00001.h5"), by_id(tmp_path / "r2" / "sedov_00001.h5")
    assert max(rel_diff(one, two).values()) < 10 * floor
    t0, t1 = totals(by_id(tmp_path / "r2" / "sedov_00000.h5")), totals(two)
    assert abs(t1[0] - t0[0]) <= 1e-13 * t0[0] and abs(t1[-1] - t0[-1]) <= 1e-12 * t0[-1]


@needs_mpi
def test_a_fallback_is_taken_by_every_rank_together(tmp_path):
    """The diamond's leapfrog fails at its sharp tip (tests/mpi/diamond.py); on 2 ranks every rank redoes the
    run from step 0 with TVD-RK2, and the answer is one process's."""
    scene = os.path.join(HERE, "mpi", "diamond.py")
    run([scene], 1, tmp_path / "r1")
    r = run([scene], 2, tmp_path / "r2")
    assert r.stderr.count("the leapfrog failed at step") == 1, r.stderr  # said once, by rank 0
    assert "1 fallback(s) of the leapfrog" in r.stderr
    one, two = by_id(tmp_path / "r1" / "diamond_00001.h5"), by_id(tmp_path / "r2" / "diamond_00001.h5")
    assert max(rel_diff(one, two, STATE + ("alpha",)).values()) < 1e-10


@needs_mpi
def test_a_snapshot_restarts_on_any_number_of_ranks(tmp_path):
    """Written on 2 ranks, it goes on on 3 and on 1; written on 1, on 2: each time the answer of one process
    run through."""
    args = ["sedov", "-p", "n=40", "--t-end", "0.03", "--output-dt", "0.015"]
    run(args, 1, tmp_path / "one")
    ref = by_id(tmp_path / "one" / "sedov_00002.h5")
    run(args, 2, tmp_path / "two")
    for src, ranks in (("two", 3), ("two", 1), ("one", 2)):
        out = tmp_path / f"{src}_on_{ranks}"
        run(["sedov", "--restart", tmp_path / src / "sedov_00001.h5"], ranks, out)
        got = by_id(out / "sedov_00002.h5")
        assert got["attrs"]["step"] == ref["attrs"]["step"]
        diff = rel_diff(ref, got)
        assert max(diff.values()) < 1e-10, (src, ranks, diff)


@needs_mpi
def test_a_restart_on_ranks_reads_only_the_parts_it_needs(tmp_path):
    """A 4-part snapshot of Sod's 2D tube (slabs along the tube) restarted on 2 ranks: each rank reads the
    positions of every second part for the cut, then whole only the parts that hold its particles (3 of 4 here: the
    2-rank cut falls inside a part of the 4-rank one), and gets the rows the whole-snapshot path gives it; together
    the ranks hold every particle once."""
    args = ["shock_tube", "-p", "dim=2", "-p", "nx=100", "--t-end", "0.02"]
    run(args, 4, tmp_path / "four")
    snap = tmp_path / "four" / "shock_tube_00001.h5"
    n = len(io.load(snap)["id"])
    cmd = [MPIEXEC, "-n", "2", sys.executable, os.path.join(HERE, "mpi", "read_parts.py"), "shock_tube", str(snap),
           str(tmp_path / "got"), "dim=2", "nx=100"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=_env())
    assert r.returncode == 0, r.stderr[-3000:]
    got = [json.load(open(tmp_path / f"got.r{k}.json")) for k in range(2)]
    assert all(g["same"] for g in got)
    ids = np.concatenate([g["ids"] for g in got])
    assert len(ids) == n and len(np.unique(ids)) == n
    assert all(len(g["whole"]) < 4 for g in got), [g["whole"] for g in got]


@needs_mpi
def test_moving_load_is_cut_afresh(tmp_path):
    """The dense half of a carried contact moves into the other rank's cells: the cut is redone (the summary
    says how often), no particle is lost or doubled, the totals hold, and the answer is one process's. This
    flow is uniform, so the viscosity's switch on approaching pairs and the conductivity's square root of a
    pressure jump act on round-off: one process with its particles in another order moves by 1e-7, and the
    bound is ten times that."""
    scene = os.path.join(HERE, "mpi", "contact.py")
    run([scene], 1, tmp_path / "r1")
    r = run([scene], 2, tmp_path / "r2")
    summary = [ln for ln in r.stderr.splitlines() if ln.startswith("ranks: 2")]
    assert summary, r.stderr
    recuts = int(summary[0].split(" re-cut")[0].rsplit(" ", 1)[-1])
    assert recuts >= 1, summary
    one, two = by_id(tmp_path / "r1" / "contact_00001.h5"), by_id(tmp_path / "r2" / "contact_00001.h5")
    assert len(np.unique(two["id"])) == len(two["id"]) == len(one["id"])
    floor = reordered_diff(scene, {}, 0.2)
    assert 0 < floor < 1e-5, floor
    assert max(rel_diff(one, two).values()) < 10 * floor
    t0, t1 = totals(by_id(tmp_path / "r2" / "contact_00000.h5")), totals(two)
    assert abs(t1[0] - t0[0]) <= 1e-13 * t0[0] and abs(t1[-1] - t0[-1]) <= 1e-12 * t0[-1]
    assert np.all(np.abs(t1[1:-1] - t0[1:-1]) <= 1e-12 * np.sqrt(t0[0] * t0[-1]))
    rec = json.load(open(tmp_path / "r2" / "run.json"))
    assert rec["ranks"] == 2 and rec["particles"] == len(one["id"])


@needs_mpi
@pytest.mark.parametrize("ranks", [2, 3])
def test_halo_holds_every_neighbour_a_brute_force_search_finds(ranks):
    r = subprocess.run([MPIEXEC, "-n", str(ranks), sys.executable, os.path.join(HERE, "mpi", "halo_check.py")],
                       capture_output=True, text=True, timeout=300, env=_env())
    assert r.returncode == 0, r.stdout + r.stderr[-2000:]
    assert "0 particles with wrong lists" in r.stdout


def _grid(xs, ys):
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel()])


def _rho_field(d, pts, period):
    """The fluid's density interpolated by the kernel onto the points (a measure that needs no particle ids;
    0 where no particle reaches)."""
    from warpsph.interp import interpolate
    f = d["tag"] == 0
    return np.nan_to_num(interpolate(d["x"][f], d["h"][f], d["m"][f] / d["rho"][f], d["rho"][f], pts,
                                     period=period)[0])


@needs_mpi
@pytest.mark.parametrize("ranks", [2, 3])
def test_adaptivity_on_ranks_conserves_and_stays_within_one_processs_order_floor(ranks, tmp_path):
    """Splits and merges on several ranks (tests/mpi/contact.py with adapt: the dense half merges, a refine box splits
    the light half as it streams through, across the ranks' borders). The contact amplifies round-off (one
    process's state moves by 2e-6 within 7 steps when its particles are given in another order), so the merges
    it decides differ between decompositions as between orders: the ranks' answer stays within twice what
    reordering one process moves it. The totals are conserved to round-off and the ids stay unique."""
    from warpsph.run import build_scene
    from warpsph.solver import Solver
    scene = os.path.join(HERE, "mpi", "contact.py")
    one = []
    for seed in (None, 1):
        sc = build_scene(scene, {"adapt": True})
        if seed is not None:
            P = sc.particles
            perm = np.random.default_rng(seed).permutation(len(P["m"]))
            for k in list(P):
                if np.ndim(P[k]) >= 1 and len(P[k]) == len(perm):
                    P[k] = np.asarray(P[k])[perm]
        s = Solver(sc, device="cpu")
        s.advance_to(sc.t_end)
        one.append(s.particles.to_numpy())
        assert s.stats["splits"] > 100 and s.stats["merges"] > 300
    period, pts = (0.25, 1.0), _grid(np.linspace(0.005, 0.245, 25), np.linspace(0.005, 0.995, 100))
    ref = _rho_field(one[0], pts, period)
    floor = float(np.mean(np.abs(_rho_field(one[1], pts, period) - ref)) / np.mean(ref))
    assert 1e-3 < floor < 0.05, floor
    r = run([scene, "-p", "adapt=true"], ranks, tmp_path / "a")
    m = [ln for ln in r.stderr.splitlines() if ln.startswith("adaptivity:")]
    splits, merges = (int(m[0].split()[k]) for k in (1, 3))
    assert splits > 100 and merges > 300, m
    first, last = by_id(tmp_path / "a" / "contact_00000.h5"), by_id(tmp_path / "a" / "contact_00001.h5")
    assert len(np.unique(last["id"])) == len(last["id"])
    assert f"{len(last['id'])} particles" in m[0]
    t0, t1 = totals(first), totals(last)
    assert abs(t1[0] - t0[0]) <= 1e-13 * t0[0] and abs(t1[-1] - t0[-1]) <= 1e-12 * t0[-1]
    assert np.all(np.abs(t1[1:-1] - t0[1:-1]) <= 1e-12 * np.sqrt(t0[0] * t0[-1]))
    dist = float(np.mean(np.abs(_rho_field(last, pts, period) - ref)) / np.mean(ref))
    assert dist < 2.0 * floor, (dist, floor)


@needs_mpi
def test_adaptivity_on_ranks_gives_the_one_process_answer(tmp_path):
    """The double Mach reflection with volume and shock adaptivity (ny = 20, 200 steps, about 300 splits and 600
    merges, made next to and across the ranks' borders) on 2 and 3 ranks: the same particles with the same ids as
    one process, and the same state to 1e-10. Merge pairs are resolved by one rule on either side of a border
    (near-equal distances broken by a key of the pair's ids, the smaller id's owner keeping the merged particle)
    and daughters take their ids in their parents' id order, so no decision depends on the decomposition. With
    each rank merging only its own pairs, one merge was lost at the border and 41 ids differed."""
    args = ["double_mach", "-p", "ny=20", "-p", "adapt=true", "-p", "adapt_shock=true", "--t-end", "0.04"]
    lines = {}
    for ranks in (1, 2, 3):
        r = run(args, ranks, tmp_path / f"r{ranks}")
        lines[ranks] = [ln for ln in r.stderr.splitlines() if ln.startswith("adaptivity:")][0]
    splits, merges = (int(lines[1].split()[k]) for k in (1, 3))
    assert splits > 200 and merges > 500, lines
    # the closing summary's counts, particles among them, are one process's
    assert lines[2] == lines[1] and lines[3] == lines[1], lines
    one = by_id(tmp_path / "r1" / snaps(tmp_path / "r1", "double_mach")[-1])
    assert one["attrs"]["step"] >= 100 and len(np.unique(one["id"])) == len(one["id"])
    for ranks in (2, 3):
        last = by_id(tmp_path / f"r{ranks}" / snaps(tmp_path / f"r{ranks}", "double_mach")[-1])
        assert last["attrs"]["ranks"] == ranks and last["attrs"]["step"] == one["attrs"]["step"]
        diff = rel_diff(one, last)
        assert max(diff.values()) < 1e-10, (ranks, diff)
    # ending on a refill of the driven layers (every rank lays them down afresh): the count is taken after it
    args = ["double_mach", "-p", "ny=20", "-p", "adapt=true", "--t-end", "0.035"]
    ends = [[ln for ln in run(args, ranks, tmp_path / f"v{ranks}").stderr.splitlines()
             if ln.startswith("adaptivity:")][0] for ranks in (1, 2)]
    assert ends[0] == ends[1], ends


@needs_mpi
def test_an_adaptive_run_restarts_on_another_number_of_ranks(tmp_path):
    """The adaptive contact written on 2 ranks continues on 3 from its middle snapshot: the new ids stay unique
    (the next id is the snapshot's), the totals of the first snapshot hold at the end, and the continued
    snapshot is in 3 parts, the 2-rank run's later parts removed."""
    scene = os.path.join(HERE, "mpi", "contact.py")
    out = tmp_path / "a"
    run([scene, "-p", "adapt=true", "--output-dt", "0.1"], 2, out)
    cmd = [MPIEXEC, "-n", "3", sys.executable, "-m", "warpsph", "run", scene, "--restart",
           str(out / "contact_00001.h5"), "--quiet"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=_env())
    assert r.returncode == 0, r.stderr[-3000:]
    last = by_id(out / "contact_00002.h5")
    assert len(np.unique(last["id"])) == len(last["id"]) and last["attrs"]["ranks"] == 3
    assert sorted(n for n in os.listdir(out) if n.startswith("contact_00002.r")) == \
        ["contact_00002.r0.h5", "contact_00002.r1.h5", "contact_00002.r2.h5"]
    t0, t1 = totals(by_id(out / "contact_00000.h5")), totals(last)
    assert abs(t1[0] - t0[0]) <= 1e-13 * t0[0] and abs(t1[-1] - t0[-1]) <= 1e-12 * t0[-1]


@needs_mpi
def test_adaptivity_next_to_a_wall_on_ranks_is_one_processs(tmp_path):
    """The adaptive cylinder (walls, an inlet and an outlet, local and shock adaptivity; about 1000 merges by
    t = 0.1) on 2 ranks: the same merges and the same particles by id as one process, and the state within ten
    times what reordering one process's particles moves it (the walls amplify round-off: 1.1e-9 here).
    Before the pairs across a border were merged (each rank merging its own pairs only), 6 of 364 merges were
    lost there by t = 0.1 and the particles differed."""
    params = {"dx": 0.05, "adapt": True}
    floor = reordered_diff("cylinder", params, 0.1)
    assert 0 < floor < 1e-7, floor
    r = run(["cylinder", "-p", "dx=0.05", "-p", "adapt=true", "--t-end", "0.1"], 1, tmp_path / "one")
    r2 = run(["cylinder", "-p", "dx=0.05", "-p", "adapt=true", "--t-end", "0.1"], 2, tmp_path / "c")
    m1, m2 = ([ln for ln in q.stderr.splitlines() if ln.startswith("adaptivity:")][0] for q in (r, r2))
    assert int(m1.split()[3]) > 500 and m1 == m2, (m1, m2)
    one, two = by_id(tmp_path / "one" / "cylinder_00001.h5"), by_id(tmp_path / "c" / "cylinder_00001.h5")
    assert len(np.unique(two["id"])) == len(two["id"])
    diff = rel_diff(one, two)
    assert max(diff.values()) < 10 * floor, (diff, floor)


@needs_mpi
def test_each_rank_writes_its_part_and_the_index_joins_them(tmp_path):
    """On R ranks each rank writes its own particles and rank 0 the index naming the parts: io.load joins them
    in id order (the one-process answer), VTK's XdmfReader reads each time as one collection of the parts, and a
    later run into the folder on fewer ranks leaves no part of the old run behind."""
    xdmf2 = pytest.importorskip("vtkmodules.vtkIOXdmf2")
    out = tmp_path / "p"
    run(["sedov", "-p", "n=24", "--t-end", "0.01"], 3, out)
    names = sorted(os.listdir(out))
    assert [n for n in names if n.startswith("sedov_00001")] == \
        ["sedov_00001.h5", "sedov_00001.r0.h5", "sedov_00001.r1.h5", "sedov_00001.r2.h5"], names
    whole = io.load(out / "sedov_00001.h5")
    parts = whole["attrs"]["parts"]
    sizes = [len(io.load(out / name)["m"]) for name, _ in parts]
    assert sizes == [n for _, n in parts] and sum(sizes) == len(whole["m"]) and max(sizes) < len(whole["m"])
    assert np.all(np.diff(whole["id"]) > 0)
    run(["sedov", "-p", "n=24", "--t-end", "0.01"], 1, tmp_path / "one")
    one = by_id(tmp_path / "one" / "sedov_00001.h5")
    assert max(rel_diff(one, whole).values()) < 1e-10
    rd = xdmf2.vtkXdmfReader()
    rd.SetFileName(str(out / "sedov.xdmf"))
    rd.Update()
    grid = rd.GetOutputDataObject(0)
    assert grid.GetNumberOfBlocks() == 3 and grid.GetNumberOfPoints() == len(whole["m"])
    # `warpsph render FOLDER` takes the last snapshot's index file (not a rank's part) and draws all its particles
    from warpsph import render
    from warpsph.cli import main
    assert os.path.basename(render.pick(str(out))) == "sedov_00001.h5"
    png = tmp_path / "rho.png"
    assert main(["render", str(out), "--field", "rho", "--out", str(png)]) == 0 and png.stat().st_size > 1000
    run(["sedov", "-p", "n=24", "--t-end", "0.01"], 2, out)
    assert not [n for n in os.listdir(out) if n.endswith(".r2.h5")], sorted(os.listdir(out))


@needs_mpi
def test_one_rank_failing_stops_every_rank_with_its_message(tmp_path):
    """Rank 1 fails while building the scene; rank 0 has gone on to the first collective. The run ends (no rank
    waits forever: the subprocess has a timeout) with rank 1's message and exit code 2."""
    r = run([os.path.join(HERE, "mpi", "fails_on_rank1.py")], 2, tmp_path / "f", expect=2)
    assert "warpsph: error: (rank 1 of 2) rank 1 cannot build this scene" in r.stderr, r.stderr


def test_mpirun_without_mpi4py_says_how_to_install_it(tmp_path):
    """A launcher's environment (PMI_SIZE = 2) without mpi4py: a clear error and exit code 2."""
    fake = tmp_path / "mpi4py"
    fake.mkdir()
    (fake / "__init__.py").write_text("raise ImportError('no MPI here')\n")
    env = _env()
    env["PMI_SIZE"] = "2"
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    r = subprocess.run([sys.executable, "-m", "warpsph", "run", "sedov", "-p", "n=16", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 2, r.stderr
    assert "warpsph: error:" in r.stderr and "2 processes" in r.stderr and ".[mpi]" in r.stderr


def test_the_cut_balances_the_count_and_refuses_more_ranks_than_occupied_cells():
    rng = np.random.default_rng(3)
    # a dense cluster and a sparse background: the cut follows the count, not the area
    x = np.concatenate([0.1 * rng.random((3000, 2)) + 0.2, rng.random((1000, 2))])
    for size in (2, 3, 5):
        dec = Decomposition(2, ((0, 1), (0, 1)), (False, False), size)
        owner = dec.cut(dec.histogram(x))[dec.codes(x)]
        counts = np.bincount(owner, minlength=size)
        cell = int(dec.histogram(x).max())
        assert counts.max() - counts.min() <= 2 * cell, (size, counts, cell)
        assert set(owner.tolist()) == set(range(size))
    dec = Decomposition(2, ((0, 1), (0, 1)), (False, False), 4)
    one_corner = np.full((50, 2), 0.01)
    one_corner[25:] = 0.99
    with pytest.raises(WarpsphError, match=r"4 ranks .* only 2 of the decomposition's cells .* at most 2 ranks"):
        dec.cut(dec.histogram(one_corner))


@needs_mpi
def test_info_names_the_mpi_library():
    r = subprocess.run([sys.executable, "-m", "warpsph", "info"], capture_output=True, text=True, timeout=120,
                       env=_env())
    assert r.returncode == 0 and "mpi " in r.stdout and "mpi4py" in r.stdout


@needs_mpi
def test_the_readme_mpi_command_runs_and_gives_the_one_process_answer(tmp_path):
    """The README's command, as a user types it (mpirun, the warpsph entry point, the scene's path), with a
    shorter t_end and an output folder added."""
    import re
    root = os.path.dirname(HERE)
    text = open(os.path.join(root, "README.md")).read()
    block = re.search(r"## Runs on several processes \(MPI\)\s+```(?:bash|sh)?\n(.*?)```", text, re.S)
    assert block, "README needs its MPI section with a code block"
    cmd = block.group(1).strip().split("&&")[-1].split()
    assert cmd[:3] == ["mpirun", "-n", "2"] and cmd[3] == "warpsph", cmd
    bindir = os.path.dirname(sys.executable)
    exe = [shutil.which("mpirun", path=bindir) or shutil.which("mpirun"), *cmd[1:3],
           shutil.which("warpsph", path=bindir) or shutil.which("warpsph"), *cmd[4:]]
    assert all(exe), exe
    extra = ["--t-end", "0.01", "--out", str(tmp_path / "r2"), "--quiet"]
    r = subprocess.run(exe + extra, capture_output=True, text=True, timeout=300, env=_env(), cwd=root)
    assert r.returncode == 0, r.stderr[-2000:]
    run(["sedov", "--t-end", "0.01"], 1, tmp_path / "r1")
    one, two = by_id(tmp_path / "r1" / "sedov_00001.h5"), by_id(tmp_path / "r2" / "sedov_00001.h5")
    assert two["attrs"]["ranks"] == 2 and max(rel_diff(one, two).values()) < 1e-10


@needs_mpi
def test_a_dry_run_on_ranks_prints_the_halo_stages_a_rank_runs(tmp_path):
    cmd = [MPIEXEC, "-n", "2", sys.executable, "-m", "warpsph", "run", "wall_shock", "-p", "dim=2", "--dry-run"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=_env())
    assert r.returncode == 0, r.stderr[-2000:]
    stages = [ln for ln in r.stdout.splitlines() if ln.startswith("stages")]
    assert len(stages) == 1, r.stdout  # printed once, by rank 0
    order = ["halo: plan, state", "neighbours", "density", "halo: h, rho", "walls (ghosts, wall distance)",
             "halo: ghosts", "gradients", "halo: gradients", "forces"]
    pos = [stages[0].find(name) for name in order]
    assert all(p >= 0 for p in pos) and pos == sorted(pos), stages[0]
    assert "ranks      2" in r.stdout


@needs_mpi
def test_list_reuse_on_ranks_builds_the_lists_every_evaluation(tmp_path):
    """list_reuse keeps lists on one process only: several ranks plan their halo with every list, so there the lists
    are built every evaluation (the run is the one without the option, bit for bit), and rank 0 says so once."""
    args = ["wall_shock", "-p", "dim=2", "-p", "nx=30", "--t-end", "0.05", "--output-dt", "0.05"]
    plain = run(args, 2, tmp_path / "plain")
    kept = run(args + ["-o", "list_reuse=true"], 2, tmp_path / "kept")
    note = "list_reuse is for one process; on 2 ranks the neighbour lists are rebuilt every evaluation"
    assert kept.stderr.count(note) == 1 and note not in plain.stderr, kept.stderr
    last = snaps(tmp_path / "plain", "wall_shock")[-1]
    a, b = by_id(tmp_path / "plain" / last), by_id(tmp_path / "kept" / last)
    assert a["attrs"]["step"] == b["attrs"]["step"] > 10
    for k in STATE:
        assert np.array_equal(a[k], b[k]), k


@needs_mpi
def test_packed_force_pass_on_ranks_is_the_gather_bit_for_bit(tmp_path):
    """On 2 ranks the packed records are packed over the halo too (its rows are the neighbours a rank's lists name
    across the cut): force_pass "packed" gives the run of "gather", bit for bit, ghosts and walls included."""
    args = ["wall_shock", "-p", "dim=2", "-p", "nx=30", "--t-end", "0.05", "--output-dt", "0.05"]
    run(args + ["-o", "force_pass=gather"], 2, tmp_path / "gather")
    run(args + ["-o", "force_pass=packed"], 2, tmp_path / "packed")
    last = snaps(tmp_path / "gather", "wall_shock")[-1]
    a, b = by_id(tmp_path / "gather" / last), by_id(tmp_path / "packed" / last)
    assert a["attrs"]["step"] == b["attrs"]["step"] > 10
    for k in STATE:
        assert np.array_equal(a[k], b[k]), k
