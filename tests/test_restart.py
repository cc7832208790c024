"""A restart continues bit for bit: every shipped scene (small), at its default integrator, run to t_end and
run again from its middle snapshot, ends in the identical state. The passes between chunks (open
boundaries, driven layers, reordering, adaptivity) fall on the same steps because the chunk lengths follow
the run's own state, and the snapshot carries their schedule and the next particle id."""
import os
import shutil

import numpy as np
import pytest

from benchmarks.fingerprint import CASES  # scene file, small parameters, t_end (about 60-300 steps on the CPU)
from tests.conftest import SCENES
from warpsph import io
from warpsph.run import build_scene, run_scene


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
