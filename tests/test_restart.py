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


@pytest.mark.parametrize("name", ["cylinder_adapt", "dmr_shock_adapt"])
def test_restart_with_kept_lists_is_bit_for_bit(tmp_path, name):
    """list_reuse=True: every chunk starts from freshly built lists, so a restart (and a redone chunk) lists what the
    run did, bit for bit, through walls, inflow, outflow, driven layers and adaptivity between chunks."""
    path, params, t_end = CASES[name]
    prm = dict(params, t_end=t_end, output_dt=0.5 * t_end)

    def scene():
        sc = build_scene(os.path.join(SCENES, path), prm)
        sc.options.update(list_reuse=True)
        return sc

    full, part = tmp_path / "full", tmp_path / "part"
    s = run_scene(scene(), str(full), device="cpu", progress=False)
    builds, updates = s.nb.builds.numpy()
    assert builds < updates
    shutil.copytree(full, part)
    os.remove(part / f"{s.scene.name}_00002.h5")
    run_scene(scene(), str(part), device="cpu", progress=False, restart=str(part / f"{s.scene.name}_00001.h5"))
    a, b = io.load(str(full / f"{s.scene.name}_00002.h5")), io.load(str(part / f"{s.scene.name}_00002.h5"))
    assert a["attrs"]["step"] == b["attrs"]["step"]
    for k in ("x", "v", "m", "e", "rho", "h", "alpha", "id", "tag"):
        assert np.array_equal(a[k], b[k]), k


@pytest.mark.parametrize("case", [
    ("shock_tube.py", {"nx": 100}, 0.05),
    ("double_mach.py", {"ny": 20, "adapt": True, "adapt_shock": True}, 0.008),
    ("cylinder.py", {"dx": 0.04, "adapt": True}, 0.03),
])
def test_a_captured_chunk_replays_the_steps_bit_for_bit(case, monkeypatch):
    """The `capture` option (the default): each chunk's step is captured once and replayed. The run's state equals,
    bit for bit, that of the same run with every step launched from Python, through the features' steps (driven
    layers, walls, inflow and outflow, adaptivity between chunks), and the replays did run."""
    import warp as wp

    from warpsph.run import build_scene
    from warpsph.solver import Solver

    f, prm, t_end = case
    replays = []
    real = wp.capture_launch
    monkeypatch.setattr(wp, "capture_launch", lambda g, *a, **k: (replays.append(1), real(g, *a, **k)))
    out = []
    for capture in (True, False):
        sc = build_scene(os.path.join(SCENES, f), dict(prm))
        sc.options.capture = capture
        s = Solver(sc, device="cpu")
        s.advance_to(t_end)
        out.append((s.particles.to_numpy(), s.step_count))
        if capture:
            assert len(replays) > s.step_count // 2, (len(replays), s.step_count)
    (a, na), (b, nb) = out
    assert na == nb and set(a) == set(b)
    for k in a:
        assert np.array_equal(a[k], b[k]), k
