"""The command line: each bad input gets a clear message and a non-zero exit, no traceback."""
import os
import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import ROOT, SCENES, TEST_SCENES

BOX = os.path.join(TEST_SCENES, "box.py")
TUBE = os.path.join(SCENES, "shock_tube.py")


def cli(*args, cwd=None):
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-m", "warpsph", *args], capture_output=True, text=True, env=env,
                       cwd=cwd or ROOT, timeout=300)
    return r.returncode, r.stdout, r.stderr


BAD = [
    (["run", TUBE, "-p", "nxx=10"], "unknown scene parameter(s) nxx", "valid: dim, eta, gamma"),
    (["run", TUBE, "-p", "nx=ten"], "nx='ten' must be a number", None),
    (["run", TUBE, "-p", "left=1,0"], "needs 3 values", None),
    (["run", TUBE, "-p", "nx"], "malformed parameter 'nx'", None),
    (["run", TUBE, "-p", "left=1,a,3"], "malformed list value", None),
    (["run", "/no/such/scene.py"], "scene file '/no/such/scene.py' not found", None),
    (["run", BOX, "--device", "cuda:7", "--dry-run"], "unknown or unavailable device 'cuda:7'", "available: cpu"),
    (["run", BOX, "-p", "rho=-1"], "density rho must be positive", "value -1.0"),
    (["run", BOX, "-p", "p=0"], "internal energy e (so pressure p) must be positive", None),
    (["run", BOX, "-p", "mass_scale=0"], "mass m must be positive", None),
    (["run", BOX, "-p", "gamma=1.0"], "gamma must be > 1", "gamma = 1.0"),
    (["run", BOX, "-p", "periodic=0", "-p", "shift=0.5"], "outside the non-periodic domain on axis 0",
     "x[0] = 1.0625"),
    (["run", TUBE, "-p", "left=0,0,1"], "left state needs positive density", None),
    (["run", BOX, "--t-end", "-1"], "--t-end must be positive", None),
    (["run", BOX, "-o", "integrator=euler", "--dry-run"], "integrator='euler' must be 'rk2', 'kdk' or 'auto'", None),
    (["run", BOX, "-o", "cfll=0.2", "--dry-run"], "unknown solver option 'cfll'", None),
    (["run", BOX, "-o", "force_pass=fast", "--dry-run"], "force_pass='fast' must be one of 'auto', 'half'", None),
    (["run", BOX, "-o", "capture=maybe", "--dry-run"], "solver option capture='maybe' must be true or false", None),
    (["run", BOX, "-o", "list_reuse=true", "-o", "prune=true", "--dry-run"],
     "list_reuse=true and prune=true exclude each other", None),
    (["run", BOX, "-o", "adapt=true", "-o", "refine_boxes=0.1 0.1 0.5", "--dry-run"], "needs lo and hi corners", None),
    (["run", BOX, "-o", "adapt=true", "-o", "refine_boxes=0.5 0.1 0.2 0.4", "--dry-run"], "has lo >= hi", None),
]


def test_refine_boxes_on_the_command_line():
    """-o refine_boxes takes text (boxes by ";", numbers by spaces or commas); the solver gets (lo, hi) pairs."""
    rc, out, err = cli("run", BOX, "-o", "adapt=true", "-o", "refine_boxes=0.1 0.1 0.5 0.5; 0.6,0.6 0.9,0.9",
                       "--dry-run")
    assert rc == 0, err
    assert "every 5 steps" in out


@pytest.mark.parametrize("args,msg,msg2", BAD)
def test_bad_input(args, msg, msg2):
    rc, out, err = cli(*args)
    assert rc == 2, (rc, err)
    assert msg in err, err
    if msg2:
        assert msg2 in err, err
    assert "Traceback" not in err and "Traceback" not in out


def test_unwritable_output_directory(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    blocker = ro / "file"
    blocker.write_text("x")
    rc, out, err = cli("run", BOX, "--out", str(blocker / "sub"), "--quiet")
    assert rc == 2 and "cannot be written" in err and "Traceback" not in err


def test_dry_run_lists_stages_and_count():
    rc, out, err = cli("run", BOX, "-p", "n=6", "--dry-run")
    assert rc == 0, err
    assert "particles  36" in out
    assert "neighbours -> density -> gradients+hessian -> forces" in out
    # a scene without walls builds no ghost stage, without adaptivity no adaptivity stage
    assert "ghost" not in out and "adapt" not in out


def test_run_writes_snapshots_and_progress(tmp_path):
    rc, out, err = cli("run", BOX, "-p", "n=6", "--out", str(tmp_path), "--t-end", "0.01", "--output-dt", "0.005")
    assert rc == 0, err
    assert sorted(os.listdir(tmp_path)) == ["box.xdmf", "box_00000.h5", "box_00001.h5", "box_00002.h5", "run.json"]
    assert "step" in err and "ETA" in err and "done:" in err
    # a line says what the first seconds are spent on (the kernel builds), before the first progress line
    lines = err.splitlines()
    first = next(i for i, ln in enumerate(lines) if ln.startswith("t = "))
    assert any("compiles its kernels" in ln for ln in lines[:first]), err
    # the closing summary: this run's steps, the particle-steps per second, and the periodic box's totals
    # conserved to round-off
    import re
    done = [ln for ln in err.splitlines() if ln.startswith("done:")][0]
    assert re.search(r"done: \d+ steps, [0-9.]+ s wall, [0-9.e+]+ particle-steps/s, 3 snapshots", done), done
    cons = [ln for ln in err.splitlines() if ln.startswith("conservation:")][0]
    got = dict(re.findall(r"(mass|momentum|energy) ([0-9.e+-]+)", cons))
    assert set(got) == {"mass", "momentum", "energy"} and all(float(v) < 1e-12 for v in got.values()), cons
    from warpsph import io
    a = io.load(os.path.join(tmp_path, "box_00002.h5"))["attrs"]
    assert a["params"]["output_dt"] == 0.005 and a["params"]["t_end"] == 0.01 and a["params"]["n"] == 6


def test_solver_options_from_the_command_line(tmp_path):
    rc, out, err = cli("run", BOX, "-p", "n=6", "-o", "integrator=kdk", "--dry-run")
    assert rc == 0, err
    assert "kick-drift-kick leapfrog" in out and "kdk_drift" in out and "rk2_stage1" not in out
    rc, out, err = cli("run", BOX, "-p", "n=6", "-o", "integrator=kdk", "-o", "cfl=0.2", "--out", str(tmp_path),
                       "--t-end", "0.005", "--quiet")
    assert rc == 0, err
    from warpsph import io
    a = io.load(os.path.join(tmp_path, "box_00001.h5"))
    assert a["attrs"]["params"]["solver_options"] == {"integrator": "kdk", "cfl": 0.2}
    assert "acc" in a and "dedt" in a  # the leapfrog's pending rates, for a restart


def test_boolean_solver_options_from_text():
    """SolverOptions.update given text for a switch reads true/false (bool('false') would be True) and
    refuses anything else, naming the option."""
    from warpsph.errors import WarpsphError
    from warpsph.scene import SolverOptions
    o = SolverOptions()
    o.update(adapt_shock="false", shift="On")
    assert o.adapt_shock is False and o.shift is True
    with pytest.raises(WarpsphError, match="adapt_merge='maybe'"):
        o.update(adapt_merge="maybe")


def test_params_record_resolved_values():
    from warpsph.run import build_scene
    sc = build_scene(TUBE, {"nx": 50})
    assert sc.params["eta"] == 1.1 and sc.params["smooth"] == 0.0 and sc.params["nx"] == 50
    assert sc.params["t_start"] == sc.t_start > 0


def test_info():
    rc, out, err = cli("info")
    assert rc == 0 and "warp " in out and "device cpu" in out


STRICT = [
    (["run", os.path.join(SCENES, "wall_shock.py"), "-p", "slip=maybe", "--dry-run"],
     "parameter slip='maybe' must be true or false", "default True"),
    (["run", os.path.join(SCENES, "wall_shock.py"), "-p", "nx=100.5", "--dry-run"],
     "parameter nx=100.5 must be an integer", "default 200"),
    (["run", os.path.join(SCENES, "wall_shock.py"), "-p", "nx=true", "--dry-run"], "parameter nx=True must be a number",
     "default 200"),
]


@pytest.mark.parametrize("args,msg,msg2", STRICT)
def test_strict_parameter_types(args, msg, msg2):
    rc, out, err = cli(*args)
    assert rc == 2 and msg in err and msg2 in err, err


def test_booleans_and_whole_numbers_are_read_as_their_type():
    from warpsph.run import build_scene
    sc = build_scene(os.path.join(SCENES, "wall_shock.py"), {"slip": 0, "nx": 40.0})
    assert sc.params["slip"] is False and sc.params["nx"] == 40 and isinstance(sc.params["nx"], int)


def test_quiet_console_and_version():
    rc, out, err = cli("--version")
    assert rc == 0 and out.strip().startswith("warpsph ")
    rc, out, err = cli("run", TUBE, "-p", "nx=50", "--dry-run", "--device", "cpu")
    assert rc == 0 and "Warp CUDA" not in err and "could not find" not in err.lower(), err
    import warp as wp
    if not wp.is_cuda_available():
        rc, out, err = cli("run", TUBE, "--dry-run", "--device", "cuda")
        assert rc == 2 and "Warp CUDA" not in err and "unknown or unavailable device 'cuda'" in err, err


def _snaps(folder):
    return sorted(f for f in os.listdir(folder) if f.endswith(".h5"))


def test_output_folder_of_another_run_is_refused_then_overwritten(tmp_path):
    out = str(tmp_path / "run")
    args = ["run", TUBE, "-p", "nx=50", "--device", "cpu", "--quiet", "--out", out]
    assert cli(*args, "--t-end", "0.1", "--output-dt", "0.05")[0] == 0
    assert _snaps(out) == ["shock_tube_00000.h5", "shock_tube_00001.h5", "shock_tube_00002.h5"]
    rc, _, err = cli(*args, "--t-end", "0.05")
    assert rc == 2 and "holds 3 snapshot(s) of another run" in err and "--overwrite" in err
    assert len(_snaps(out)) == 3  # nothing was touched
    assert cli(*args, "--t-end", "0.05", "--overwrite")[0] == 0
    # the old run's later snapshot is gone: the folder holds this run only
    assert _snaps(out) == ["shock_tube_00000.h5", "shock_tube_00001.h5"]
    from warpsph import io
    assert io.load(os.path.join(out, "shock_tube_00001.h5"))["attrs"]["time"] == pytest.approx(0.05)


def test_restart_continues_in_its_own_folder_without_stale_snapshots(tmp_path):
    out = str(tmp_path / "run")
    base = ["run", TUBE, "-p", "nx=50", "--device", "cpu", "--quiet"]
    assert cli(*base, "--out", out, "--t-end", "0.15", "--output-dt", "0.05")[0] == 0
    assert len(_snaps(out)) == 4
    # restart from snapshot 1 with an earlier end: its folder keeps 0 and 1, the continuation writes 2, and the
    # old run's snapshot 3 is removed
    rc, _, err = cli(*base, "--restart", os.path.join(out, "shock_tube_00001.h5"), "--t-end", "0.1",
                     "--output-dt", "0.05")
    assert rc == 0, err
    assert _snaps(out) == ["shock_tube_00000.h5", "shock_tube_00001.h5", "shock_tube_00002.h5"]


def test_scene_discovery_from_any_folder(tmp_path):
    rc, out, err = cli("scenes", cwd=str(tmp_path))
    assert rc == 0
    for f in os.listdir(SCENES):
        if f.endswith(".py") and not f.startswith("_"):
            line = [ln for ln in out.splitlines() if ln.startswith(f[:-3] + " ")]
            assert line and len(line[0].split(None, 1)[1]) > 10, (f, out)
    rc, out, err = cli("run", "sedov", "-p", "n=40", "--dry-run", "--device", "cpu", cwd=str(tmp_path))
    assert rc == 0 and "scene      sedov" in out, err
    rc, out, err = cli("run", "cylinder", "--help", cwd=str(tmp_path))
    assert rc == 0 and "parameters (-p name=value), with their defaults:" in out
    assert any(ln.split() == ["mach", "3.0"] for ln in out.splitlines()) and "Billig" in out
    rc, out, err = cli("run", "nosuch", cwd=str(tmp_path))
    assert rc == 2 and "no scene named 'nosuch'" in err and "shock_tube" in err


def test_run_json_records_the_run(tmp_path):
    import json
    out = str(tmp_path / "run")
    rc, _, err = cli("run", TUBE, "-p", "nx=50", "-o", "integrator=rk2", "--device", "cpu", "--quiet", "--out", out,
                     "--t-end", "0.05")
    assert rc == 0, err
    rec = json.load(open(os.path.join(out, "run.json")))
    assert rec["status"] == "completed" and rec["scene"] == "shock_tube" and rec["params"]["nx"] == 50
    assert rec["options"]["integrator"] == "rk2" and rec["device"] == "cpu" and rec["fallbacks"] == []
    assert rec["time"] == pytest.approx(0.05) and rec["steps"] > 0 and "-p nx=50" in rec["command"]


def test_eta_is_honest_after_a_slow_start(monkeypatch):
    """The ETA counts from the first chunk's end: 10 s of kernel builds before it, then 1 % of the run per second.
    At 6 % the estimate is the true 94 s (the old whole-wall estimate said 235 s)."""
    import io as _io
    from types import SimpleNamespace

    import warpsph.driver as S
    clock = {"now": 0.0}
    monkeypatch.setattr(S._time, "time", lambda: clock["now"])
    out = _io.StringIO()
    cb = S.progress_printer(out, every=0.0)
    fake = SimpleNamespace(time=0.0, scene=SimpleNamespace(t_end=1.0), stats={}, step_count=0, dt_last=1e-3,
                           particles=SimpleNamespace(n=10))
    for now, frac in ((10.0, 0.01), (12.0, 0.03), (15.0, 0.06)):
        clock["now"], fake.time = now, frac
        cb(fake)
    eta = float(out.getvalue().strip().splitlines()[-1].split("ETA ")[1].split(" s")[0])
    true = (1.0 - 0.06) / 0.01
    assert 0.5 * true < eta < 2.0 * true


def test_restart_takes_the_snapshots_parameters_and_refuses_others_without_override(tmp_path):
    from warpsph import io
    out = str(tmp_path / "run")
    base = ["run", TUBE, "--device", "cpu", "--quiet"]
    assert cli(*base, "-p", "nx=60", "-o", "cfl=0.25", "--out", out, "--t-end", "0.1", "--output-dt", "0.05")[0] == 0
    full = io.load(os.path.join(out, "shock_tube_00002.h5"))
    snap = os.path.join(out, "shock_tube_00001.h5")
    # no -p, no -o: the snapshot's nx = 60 and cfl = 0.25 are used, and the continuation is bit for bit
    rc, _, err = cli(*base, "--restart", snap)
    assert rc == 0, err
    again = io.load(os.path.join(out, "shock_tube_00002.h5"))
    assert again["attrs"]["params"]["nx"] == 60 and np.array_equal(full["x"], again["x"])
    # another value is refused, naming it, unless --override
    for extra, words in ((["-p", "nx=80"], "nx: 60 in the snapshot, 80 now"),
                         (["-o", "cfl=0.3"], "option cfl: 0.25 in the snapshot, 0.3 now")):
        rc, _, err = cli(*base, "--restart", snap, *extra)
        assert rc == 2 and words in err and "--override" in err, err
    rc, _, err = cli(*base, "--restart", snap, "-o", "cfl=0.3", "--override")
    assert rc == 0, err
    a = io.load(os.path.join(out, "shock_tube_00002.h5"))["attrs"]
    assert a["params"]["overrides"] == {f"step {io.load(snap)['attrs']['step']}: option cfl": [0.25, 0.3]}


def test_an_allocation_that_fails_is_a_clean_error(tmp_path, monkeypatch, capsys):
    # neighbour lists a billion wide: hundreds of GB that no machine running the tests has; the size
    # estimate's own build on the particles (a small scene: all of them) fails first
    rc, _, err = cli("run", TUBE, "-p", "nx=50", "-o", "kmax=1000000000", "--device", "cpu", "--quiet",
                     "--out", str(tmp_path / "oom"))
    assert rc == 2 and "warpsph: error: out of memory estimating the run's size: Failed to allocate" in err, err
    assert "Traceback" not in err and "--precision float32" in err
    # an estimate that passes and an allocation that fails anyway: the same clean error from the solver's set-up
    import warpsph.estimate
    from warpsph.cli import main
    monkeypatch.setattr(warpsph.estimate, "estimate", lambda scene, dev, prec=None: {"device_bytes": 0, "host_bytes": 0,
                                                                                      "n": 1})
    assert main(["run", TUBE, "-p", "nx=50", "-o", "kmax=1000000000", "--device", "cpu", "--quiet",
                 "--out", str(tmp_path / "oom2")]) == 2
    assert "out of memory setting the solver up: Failed to allocate" in capsys.readouterr().err


def test_estimate_counts_the_solver_arrays():
    """The size estimate (built on small subsets of the particles, fitted to the capacity) against the arrays
    the solver allocates for the whole scene: never below, at most 5 % above (the neighbour table)."""
    from warpsph.estimate import device_bytes, estimate
    from warpsph.run import build_scene, resolve_scene
    from warpsph.solver import Solver, resolve_device

    dev = resolve_device("cpu")
    for name, params in (("shock_tube", {}), ("sedov", {}), ("cylinder", {"adapt": True, "dx": 0.04}),
                         ("sphere3d", {"dx": 0.025})):
        est = estimate(build_scene(resolve_scene(name), params), dev)
        actual = device_bytes(Solver(build_scene(resolve_scene(name), params), device="cpu"))
        assert actual <= est["device_bytes"] <= 1.05 * actual, (name, est["device_bytes"], actual)
        assert est["host_bytes"] > 0 and est["step_s"] > 0 and est["steps"] > 0
        if est["n"] > 2048:
            assert est["solver"].particles.n <= 1024  # the estimate itself allocates little


def test_dry_run_prints_memory_and_time():
    rc, out, err = cli("run", "sedov", "--dry-run", "--device", "cpu")
    assert rc == 0, err
    assert "particles  7854" in out
    import re
    mem = re.search(r"memory     device ([0-9.]+) MB \((\d+) B a particle, capacity (\d+)\), host ([0-9.]+) MB; "
                    r"free on cpu: ", out)
    assert mem and 300 < int(mem.group(2)) < 1500, out
    assert re.search(r"time       about [0-9.]+ ms a step \(2e\+05 particle-steps/s recorded for 2D float64", out)
    assert re.search(r"steps      about \d+ at the starting time step", out)


def test_a_run_larger_than_free_memory_is_refused_before_allocating(tmp_path, monkeypatch, capsys):
    import warpsph.estimate
    import warpsph.solver
    from warpsph.cli import main
    monkeypatch.setattr(warpsph.estimate, "free_memory", lambda device: 4000)

    def no_solver(*a, **k):
        raise AssertionError("the solver was built")
    monkeypatch.setattr(warpsph.solver.Solver, "__init__", no_solver)
    monkeypatch.setattr(warpsph.estimate, "_build", lambda scene, prec: (10 ** 6, 1100, _Stub()))
    out = tmp_path / "big"
    assert main(["run", TUBE, "-p", "nx=50", "--device", "cpu", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "warpsph: error: the run needs about" in err and "4 kB is free" in err, err
    assert not out.exists()


def test_the_size_estimate_is_skipped_where_memory_plainly_suffices(tmp_path, monkeypatch):
    """A run far below the free memory (8 kB a particle of capacity, four times over) starts without building the
    estimate's two small solvers; one near the limit builds them (and here, with 4 kB free, is refused)."""
    import warpsph.estimate
    from warpsph.cli import main
    calls = []
    real = warpsph.estimate.estimate

    def counted(*a, **k):
        calls.append(1)
        return real(*a, **k)
    monkeypatch.setattr(warpsph.estimate, "estimate", counted)
    assert main(["run", TUBE, "-p", "nx=50", "--t-end", "0.01", "--device", "cpu", "--quiet", "--out",
                 str(tmp_path / "a")]) == 0
    assert calls == []
    monkeypatch.setattr(warpsph.estimate, "free_memory", lambda device: 4000)
    assert main(["run", TUBE, "-p", "nx=50", "--t-end", "0.01", "--device", "cpu", "--quiet", "--out",
                 str(tmp_path / "b")]) == 2
    assert calls == [1]
    assert main(["run", TUBE, "-p", "nx=50", "--device", "cpu", "--dry-run"]) == 0  # --dry-run always estimates
    assert calls == [1, 1]


class _Stub:
    """Stands in for the estimate's small solver (test_a_run_larger_than_free_memory_is_refused_before_allocating)."""
    kdk = False

    class particles:
        n = 1

    @staticmethod
    def state_numpy():
        return {"x": np.zeros(1)}
