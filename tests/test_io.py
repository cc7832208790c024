"""Snapshots: round trip, XDMF index, atomic writes, restart that continues bit for bit."""
import os

import numpy as np
import pytest

from tests.conftest import TEST_SCENES
from warpsph import io
from warpsph.errors import WarpsphError
from warpsph.run import build_scene, run_scene

BOX = os.path.join(TEST_SCENES, "box.py")


def _run(out, t_end=0.02, output_dt=0.01, restart=None, integrator="rk2"):
    sc = build_scene(BOX, {"n": 10, "dim": 2, "amplitude": 0.2, "t_end": t_end, "output_dt": output_dt})
    sc.options.update(integrator=integrator)
    return run_scene(sc, str(out), device="cpu", restart=restart, progress=False)


def test_round_trip_and_xdmf(tmp_path):
    s = _run(tmp_path)
    files = sorted(f for f in os.listdir(tmp_path) if f.endswith(".h5"))
    assert files == ["box_00000.h5", "box_00001.h5", "box_00002.h5"]
    assert not [f for f in os.listdir(tmp_path) if f.endswith(".part")]
    snap = io.load(os.path.join(tmp_path, files[-1]))
    state = s.state_numpy()
    for k in ("x", "v", "m", "rho", "p", "e", "h", "id", "tag", "alpha", "entropy_prev"):
        assert np.array_equal(snap[k], state[k]), k
    a = snap["attrs"]
    assert a["scene"] == "box" and a["dim"] == 2 and abs(a["time"] - 0.02) < 1e-15
    assert a["params"]["n"] == 10 and a["params"]["amplitude"] == 0.2 and a["params"]["gamma"] == 1.4
    assert a["step"] == s.step_count and a["version"]
    xdmf = open(os.path.join(tmp_path, "box.xdmf")).read()
    for f in files:
        assert f"{f}:/particles/x" in xdmf
    assert xdmf.count("<Time Value=") == 3


@pytest.mark.parametrize("integrator", ["rk2", "kdk"])
def test_restart_continues_bit_for_bit(tmp_path, integrator):
    full = tmp_path / "full"
    _run(full, t_end=0.03, output_dt=0.01, integrator=integrator)
    part = tmp_path / "part"
    _run(part, t_end=0.01, output_dt=0.01, integrator=integrator)
    os.makedirs(part, exist_ok=True)
    _run(part, t_end=0.03, output_dt=0.01, restart=os.path.join(part, "box_00001.h5"), integrator=integrator)
    a = io.load(os.path.join(full, "box_00003.h5"))
    b = io.load(os.path.join(part, "box_00003.h5"))
    for k in ("x", "v", "e", "rho", "h", "alpha", "id"):
        assert np.array_equal(a[k], b[k]), k
    assert a["attrs"]["step"] == b["attrs"]["step"]
    xdmf = open(os.path.join(part, "box.xdmf")).read()
    assert xdmf.count("<Time Value=") == 4


def test_interrupted_write_leaves_no_final_file(tmp_path, monkeypatch):
    path = os.path.join(tmp_path, "s_00000.h5")
    fields = {"x": np.zeros((3, 2)), "v": np.zeros((3, 2)), "m": np.ones(3)}

    real = io.h5py.Group.create_dataset

    def boom(self, name, data=None, **kw):
        if name == "v":
            raise OSError("disk full (simulated)")
        return real(self, name, data=data, **kw)

    monkeypatch.setattr(io.h5py.Group, "create_dataset", boom)
    with pytest.raises(WarpsphError):
        io.write_snapshot(path, fields, {"dim": 2})
    assert not os.path.exists(path)
    assert not os.path.exists(path + ".part")


def test_load_missing_file():
    with pytest.raises(WarpsphError, match="does not exist"):
        io.load("/nonexistent/x.h5")


@pytest.mark.parametrize("integrator", ["rk2", "kdk"])
def test_results_do_not_depend_on_chunking(integrator):
    # a chunk may run past an output time; those no-op steps must change nothing at all (with the
    # leapfrog, not even the rates kept for the next opening kick)
    from warpsph.solver import Solver

    def run(extra):
        sc = build_scene(BOX, {"n": 10, "dim": 2, "amplitude": 0.2, "t_end": 0.03, "output_dt": 0.01})
        sc.options.update(integrator=integrator)
        s = Solver(sc, device="cpu")
        for t in sc.output_times():
            s.advance_to(t)
            for _ in range(extra):  # steps with nothing left to do before the output
                s.step()
            s.sync(None)
        assert abs(s.time - 0.03) < 1e-15
        return s.particles.to_numpy(("x", "v", "e", "h", "alpha", "rho")), s.step_count

    (a, na), (b, nb) = run(0), run(50)
    assert na == nb
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def test_xdmf_reads_in_meshio_and_vtk(tmp_path):
    """The XDMF index is a time series that meshio and VTK's XdmfReader (ParaView's) read: Polyvertex cells with
    their connectivity, and tag and id for every particle, so a viewer can hide ghosts and buffers."""
    meshio = pytest.importorskip("meshio")
    xdmf2 = pytest.importorskip("vtkmodules.vtkIOXdmf2")
    s = _run(tmp_path)
    path = os.path.join(tmp_path, "box.xdmf")
    with meshio.xdmf.TimeSeriesReader(path) as r:
        points, cells = r.read_points_cells()
        assert r.num_steps == 3 and cells[0].type == "vertex" and len(cells[0].data) == len(points)
        t, pd, _ = r.read_data(2)
        assert t == pytest.approx(0.02)
        assert np.array_equal(pd["id"], s.state_numpy()["id"]) and np.array_equal(pd["tag"], s.state_numpy()["tag"])
    rd = xdmf2.vtkXdmfReader()
    rd.SetFileName(path)
    rd.Update()
    grid = rd.GetOutputDataObject(0)
    n = s.particles.n
    assert grid.GetNumberOfPoints() == n and grid.GetNumberOfCells() == n
    assert grid.GetPointData().GetArray("tag") is not None and grid.GetPointData().GetArray("id") is not None


def test_stored_pressure_is_the_gradient_pass_eos(tmp_path):
    """The README's note on stored fields: p comes from the last evaluation's EOS (the leapfrog's predicted state),
    so it matches (gamma - 1) rho e of the stored state to the closing kick's change, not exactly."""
    from tests.conftest import SCENES
    sc = build_scene(os.path.join(SCENES, "wall_shock.py"), {"nx": 100, "t_end": 0.2})
    run_scene(sc, str(tmp_path), device="cpu", progress=False)
    d = io.load(os.path.join(tmp_path, "wall_shock_00001.h5"))
    f = d["tag"] == 0
    eos = (sc.gamma - 1.0) * d["rho"][f] * d["e"][f]
    rel = np.abs(d["p"][f] - eos) / eos
    assert rel.max() < 1e-2 and rel.max() > 0.0


def test_a_late_start_writes_its_own_times(tmp_path):
    """A scene starting at t_start > 0 (the shock tube's default): the first snapshot holds t_start, the
    others t_start + k output_dt and t_end, and a restart from one goes on to the same end state."""
    from tests.conftest import SCENES
    tube = os.path.join(SCENES, "shock_tube.py")
    prm = {"nx": 400, "t_end": 0.2, "output_dt": 0.08}
    sc = build_scene(tube, prm)
    ts = sc.t_start
    assert 0 < ts < 0.02
    run_scene(sc, str(tmp_path / "a"), device="cpu", progress=False)
    times = [io.load(str(tmp_path / "a" / f"shock_tube_0000{k}.h5"))["attrs"]["time"] for k in range(4)]
    assert times == pytest.approx([ts, ts + 0.08, ts + 0.16, 0.2], rel=1e-12)
    assert not os.path.exists(tmp_path / "a" / "shock_tube_00004.h5")
    first = io.load(str(tmp_path / "a" / "shock_tube_00003.h5"))
    run_scene(build_scene(tube, prm), str(tmp_path / "a"), device="cpu", progress=False,
              restart=str(tmp_path / "a" / "shock_tube_00001.h5"))
    b = io.load(str(tmp_path / "a" / "shock_tube_00003.h5"))
    assert b["attrs"]["time"] == pytest.approx(0.2, rel=1e-12)
    # the same state to round-off (particle order may differ after a restart: issue 23 makes it bit for bit)
    oa, ob = np.argsort(first["id"]), np.argsort(b["id"])
    for k in ("x", "v", "e", "rho", "h"):
        assert np.allclose(first[k][oa], b[k][ob], rtol=1e-10, atol=1e-12), k
    with pytest.raises(WarpsphError, match="t_start"):
        sc2 = build_scene(tube, prm)
        sc2.t_start = 0.2
        sc2.validate()


def test_xdmf_of_a_1d_run_reads_in_vtk_without_a_warning(tmp_path):
    """1D: the velocity is one scalar component, vx; VTK's XdmfReader reads the series and says nothing."""
    xdmf2 = pytest.importorskip("vtkmodules.vtkIOXdmf2")
    from vtkmodules.vtkCommonCore import vtkOutputWindow, vtkStringOutputWindow
    from tests.conftest import SCENES
    s = run_scene(build_scene(os.path.join(SCENES, "shock_tube.py"), {"nx": 50}), str(tmp_path), device="cpu",
                  progress=False)
    w = vtkStringOutputWindow()
    vtkOutputWindow.SetInstance(w)
    try:
        rd = xdmf2.vtkXdmfReader()
        rd.SetFileName(os.path.join(tmp_path, "shock_tube.xdmf"))
        rd.Update()
    finally:
        vtkOutputWindow.SetInstance(None)
    g = rd.GetOutputDataObject(0)
    assert g.GetNumberOfPoints() == s.particles.n
    vx = g.GetPointData().GetArray("vx")
    assert vx is not None and vx.GetNumberOfComponents() == 1
    first = io.load(os.path.join(tmp_path, "shock_tube_00000.h5"))  # the reader's first time step
    assert np.allclose([vx.GetValue(i) for i in range(g.GetNumberOfPoints())], first["v"][:, 0])
    assert w.GetOutput().strip() == "", w.GetOutput()


def test_an_allocation_failure_mid_run_keeps_the_snapshots_and_marks_the_run_failed(tmp_path, monkeypatch):
    """The README: a failure mid-run is a clean error, the snapshots before it stay complete, run.json says
    failed. The second output interval's advance is made to fail as Warp's allocator does."""
    import json
    from warpsph.solver import Solver
    real = Solver.advance_to
    calls = []

    def advance(self, t, progress=None):
        calls.append(t)
        if len(calls) == 2:
            raise RuntimeError("Failed to allocate 123 bytes on device 'cpu'")
        return real(self, t, progress)

    monkeypatch.setattr(Solver, "advance_to", advance)
    with pytest.raises(WarpsphError, match=r"out of memory at step \d+, t = .*the snapshots written before are "
                                           r"complete.*Failed to allocate 123 bytes"):
        _run(tmp_path, t_end=0.02, output_dt=0.01)
    assert sorted(f for f in os.listdir(tmp_path) if f.endswith(".h5")) == ["box_00000.h5", "box_00001.h5"]
    assert not [f for f in os.listdir(tmp_path) if f.endswith(".part")]
    assert io.load(os.path.join(tmp_path, "box_00001.h5"))["attrs"]["time"] == pytest.approx(0.01)
    rec = json.load(open(os.path.join(tmp_path, "run.json")))
    assert rec["status"] == "failed" and "Failed to allocate 123 bytes" in rec["message"]
