"""A restart continues bit for bit: every shipped scene (small), at its default integrator, run to t_end and
run again from its middle snapshot, ends in the identical state. The passes between chunks (open
boundaries, driven layers, reordering, adaptivity) fall on the same steps because the chunk lengths follow
the run's own state, and the snapshot carries their schedule and the next particle id."""
import os
import shutil

import numpy as np
import pytest

from tests.conftest import SCENES
from warpsph import io
from warpsph.run import build_scene, run_scene

# scene file, small parameters, t_end (about 60-300 steps on the CPU)
CASES = {
    "shock_tube": ("shock_tube.py", {"nx": 200}, 0.2),
    "wall_shock": ("wall_shock.py", {"nx": 100}, 0.2),
    "blast": ("blast.py", {"nx": 200}, 0.01),
    "sedov": ("sedov.py", {"n": 24}, 0.02),
    "noh": ("noh.py", {"n": 24}, 0.1),
    "compression_corner": ("compression_corner.py", {"dx": 0.05}, 0.2),
    "corner_adapt": ("compression_corner.py", {"dx": 0.05, "adapt": True}, 0.2),
    "biconvex_airfoil": ("biconvex_airfoil.py", {"dx": 0.05}, 0.15),
    "cylinder": ("cylinder.py", {"dx": 0.05}, 0.2),
    "cylinder_adapt": ("cylinder.py", {"dx": 0.05, "adapt": True}, 0.2),
    "sphere3d": ("sphere3d.py", {"dx": 0.05}, 0.04),
    "double_mach": ("double_mach.py", {"ny": 20}, 0.03),
    "dmr_shock_adapt": ("double_mach.py", {"ny": 20, "adapt_shock": True}, 0.03),
}


@pytest.mark.parametrize("name", list(CASES))
def test_restart_is_bit_for_bit(tmp_path, name):
    path, params, t_end = CASES[name]
    prm = dict(params, t_end=t_end, output_dt=0.5 * t_end)
    full, part = tmp_path / "full", tmp_path / "part"
    s = run_scene(build_scene(os.path.join(SCENES, path), prm), str(full), device="cpu", progress=False)
    sc_name = s.scene.name
    assert s.step_count >= 20, s.step_count
    shutil.copytree(full, part)
    os.remove(part / f"{sc_name}_00002.h5")
    r = run_scene(build_scene(os.path.join(SCENES, path), prm), str(part), device="cpu", progress=False,
                  restart=str(part / f"{sc_name}_00001.h5"))
    a, b = io.load(str(full / f"{sc_name}_00002.h5")), io.load(str(part / f"{sc_name}_00002.h5"))
    assert a["attrs"]["step"] == b["attrs"]["step"] == s.step_count == r.step_count
    assert len(a["m"]) == len(b["m"])
    for k in ("x", "v", "m", "e", "rho", "h", "alpha", "id", "tag"):
        assert np.array_equal(a[k], b[k]), (k, float(np.max(np.abs(np.asarray(a[k], float) - np.asarray(b[k], float)))))
