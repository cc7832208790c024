"""The command line: each bad input gets a clear message and a non-zero exit, no traceback."""
import os
import subprocess
import sys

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
]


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
    assert sorted(os.listdir(tmp_path)) == ["box.xdmf", "box_00000.h5", "box_00001.h5", "box_00002.h5"]
    assert "step" in err and "ETA" in err and "done:" in err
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
    assert sc.params["eta"] == 1.1 and sc.params["smooth"] == 2.0 and sc.params["nx"] == 50


def test_info():
    rc, out, err = cli("info")
    assert rc == 0 and "warp " in out and "device cpu" in out
