"""Conservation to round-off, the dissipation switch applied once per step, and the integrators' order."""
import math

import numpy as np
import pytest
import warp as wp

from tests.conftest import TEST_SCENES
from warpsph.run import build_scene
from warpsph.errors import SimulationFailure
from warpsph.solver import Solver
import os


def _box_steps(n, dim, steps, integrator="rk2"):
    """A periodic box of gas with a random velocity field, advanced exactly `steps` steps."""
    sc = build_scene(os.path.join(TEST_SCENES, "box.py"), {"n": n, "dim": dim, "amplitude": 0.3, "t_end": 10.0})
    sc.options.update(integrator=integrator)
    s = Solver(sc, device="cpu")
    s.initialise()
    t0 = s.totals()
    c = s.clock.numpy()
    c[2] = 1e9
    s.clock.assign(c)
    for _ in range(steps):
        s.step()
    s.sync(None)
    assert s.step_count == steps
    return sc, s, t0, s.totals()


@pytest.mark.parametrize("integrator", ["rk2", "kdk"])
def test_periodic_box_conserves_mass_momentum_energy_over_1000_steps(integrator):
    sc, s, t0, t1 = _box_steps(12, 2, 1000, integrator)
    m0 = t0["mass"]
    assert abs(t1["mass"] - m0) <= 1e-14 * m0
    pscale = np.sqrt(m0 * 2 * t0["energy"])  # momentum scale
    assert np.max(np.abs(t1["momentum"] - t0["momentum"])) < 1e-12 * pscale
    assert abs(t1["energy"] - t0["energy"]) < 1e-12 * abs(t0["energy"])
    # the flow did something: kinetic energy was exchanged with heat
    d = s.particles.to_numpy(("v",))
    assert not np.allclose(d["v"], sc.particles["v"])


@pytest.mark.parametrize("integrator", ["rk2", "kdk"])
def test_switch_decays_once_per_step(integrator):
    # gas at rest: the entropy does not change, so alpha decays as
    # alpha_min + (alpha0 - alpha_min) exp(-sum(dt) / (decay * h / c)), applied once per step
    sc = build_scene(os.path.join(TEST_SCENES, "box.py"), {"n": 8, "dim": 2, "t_end": 10.0})
    sc.options.update(integrator=integrator)
    a0 = 0.9
    sc.particles["alpha"] = np.full(len(sc.particles["m"]), a0)
    s = Solver(sc, device="cpu")
    s.initialise()
    c = s.clock.numpy()
    c[2] = 1e9
    s.clock.assign(c)
    dts = []
    for _ in range(6):
        s.step()
        dts.append(float(s.clock.numpy()[1]))
    d = s.particles.to_numpy(("alpha", "h", "cs"))
    tau = d["h"][0] / d["cs"][0]
    o = s.opts
    # rk2: the switch of step k (its first evaluation, at t^k) spans dt of step k-1: after 6 steps,
    # 5 updates (dt_1 .. dt_5); kdk: the one evaluation is at the step's end, 6 updates
    span = sum(dts[:5]) if integrator == "rk2" else sum(dts)
    expect = o.alpha_min + (a0 - o.alpha_min) * math.exp(-span / (o.decay * tau))
    assert np.allclose(d["alpha"], expect, rtol=1e-9)
    twice = o.alpha_min + (a0 - o.alpha_min) * math.exp(-2 * span / (o.decay * tau))
    assert abs(expect - twice) > 1e-4


def _wave_run(dt, t_end=0.2, integrator="rk2"):
    sc = build_scene(os.path.join(TEST_SCENES, "box.py"), {"n": 32, "dim": 1, "t_end": t_end})
    x = sc.particles["x"][:, 0]
    sc.particles["v"] = (0.01 * np.sin(2 * np.pi * x))[:, None]
    sc.options.update(cfl=100.0, dt_max=dt, switch=False, alpha_max=0.0, alpha_min=0.0, alpha_u=0.0,
                      integrator=integrator)
    s = Solver(sc, device="cpu")
    s.advance_to(t_end)
    return s.particles.to_numpy(("v", "id"))


@pytest.mark.parametrize("integrator", ["rk2", "kdk"])
def test_integrator_is_second_order_in_time(integrator):
    # the same particles, smaller and smaller fixed steps: the time error falls 4x per halving
    ref = _wave_run(0.2 / 512, integrator=integrator)
    errs = []
    for k in (32, 64, 128):
        d = _wave_run(0.2 / k, integrator=integrator)
        assert np.all(d["id"] == ref["id"])
        errs.append(np.abs(d["v"] - ref["v"]).max())
    r1, r2 = errs[0] / errs[1], errs[1] / errs[2]
    print("time errors", errs, "ratios", r1, r2)
    assert 3.3 < r1 < 4.7 and 3.3 < r2 < 4.7


@pytest.mark.parametrize("integrator", ["rk2", "kdk"])
def test_overflowing_lists_are_redone_not_truncated(integrator):
    # start with lists far too short: the chunk is rolled back and redone with longer lists, and the
    # result is bit for bit the run that had long enough lists from the start
    def run(kmax):
        sc = build_scene(os.path.join(TEST_SCENES, "box.py"), {"n": 10, "dim": 2, "amplitude": 0.3, "t_end": 0.02})
        sc.options.update(kmax=kmax, integrator=integrator)
        s = Solver(sc, device="cpu")
        s.advance_to(sc.t_end)
        return s, s.particles.to_numpy(("x", "v", "e", "h"))

    small, a = run(6)
    big, b = run(64)
    assert small.rollbacks >= 1 and small.nb.kmax > 6
    assert big.rollbacks == 0
    for k in a:
        assert np.array_equal(a[k], b[k]), k


@pytest.mark.parametrize("integrator", ["rk2", "kdk"])
def test_3d_box_conserves_over_200_steps(integrator):
    sc, s, t0, t1 = _box_steps(8, 3, 200, integrator)
    pscale = np.sqrt(t0["mass"] * 2 * t0["energy"])
    assert np.max(np.abs(t1["momentum"] - t0["momentum"])) < 1e-12 * pscale
    assert abs(t1["energy"] - t0["energy"]) < 1e-12 * abs(t0["energy"])
    assert s.stats["h_unconverged"] == 0


def test_pruned_lists_give_the_same_run():
    """prune=True (lists cut to the kernel support after the density pass) changes nothing but speed."""
    runs = []
    for prune in (False, True):
        sc = build_scene(os.path.join(TEST_SCENES, "box.py"), {"n": 12, "dim": 2, "amplitude": 0.3, "t_end": 0.1})
        sc.options.update(prune=prune)
        s = Solver(sc, device="cpu")
        s.advance_to(sc.t_end)
        assert s.step_count > 15
        runs.append(s.particles.to_numpy(("x", "v", "e", "rho", "h")))
    for k in runs[0]:
        assert np.allclose(runs[0][k], runs[1][k], rtol=1e-12, atol=1e-14), k


@pytest.mark.parametrize("integrator", ["kdk", "rk2"])
def test_kept_lists_conserve_and_give_the_run_of_fresh_lists(integrator):
    """list_reuse=True: the lists are kept over evaluations (built in fewer than two thirds of them here), the run
    conserves mass, momentum and energy to round-off, and it is the run with lists built every evaluation up to
    the summation order (the kept lists hold the same pairs inside the kernels' support, in another order)."""
    runs = []
    for reuse in (False, True):
        sc = build_scene(os.path.join(TEST_SCENES, "box.py"), {"n": 12, "dim": 2, "amplitude": 0.3, "t_end": 10.0})
        sc.options.update(list_reuse=reuse, integrator=integrator)
        s = Solver(sc, device="cpu")
        s.initialise()
        t0 = s.totals()
        s.advance_to(0.3)
        assert s.step_count > 40
        _conserved(s, t0)
        assert abs(s.totals()["mass"] - t0["mass"]) <= 1e-14 * t0["mass"]
        runs.append(s.particles.to_numpy(("x", "v", "e", "rho", "h")))
        builds, updates = s.nb.builds.numpy()
        if reuse:
            assert updates >= s.step_count and builds < 0.67 * updates, (builds, updates)
    for k in runs[0]:
        assert np.allclose(runs[0][k], runs[1][k], rtol=1e-10, atol=1e-12), k


def _auto_box(fail_when):
    """A periodic box with integrator "auto" (fallback_steps 100) whose health check is made to fail at the
    chunk ends where fail_when(solver) says so; returns the solver, the failed steps and the start totals."""
    sc = build_scene(os.path.join(TEST_SCENES, "box.py"), {"n": 10, "dim": 2, "amplitude": 0.3, "t_end": 4.0})
    sc.options.update(integrator="auto", fallback_steps=100)
    s = Solver(sc, device="cpu")
    s.initialise()
    t0 = s.totals()
    injected = _inject_failures(s, fail_when)
    s.advance_to(sc.t_end)
    return sc, s, injected, t0


def _inject_failures(s, fail_when):
    """Make the solver's health check fail at the chunk ends where fail_when(solver, step, failed so far) says so
    (a made-up non-positive internal energy); returns the list the failed steps are appended to."""
    sync = s.sync
    injected = []

    def failing_sync(progress):
        step = int(s.step_dev.numpy()[0])
        if fail_when(s, step, injected):
            injected.append(step)
            s.fail.assign(np.array([1, step, -1, 2], dtype=np.int32))
        return sync(progress)

    s.sync = failing_sync
    return injected


def _conserved(s, t0):
    t1 = s.totals()
    pscale = np.sqrt(t0["mass"] * 2 * t0["energy"])
    assert np.max(np.abs(t1["momentum"] - t0["momentum"])) < 1e-12 * pscale
    assert abs(t1["energy"] - t0["energy"]) < 1e-12 * abs(t0["energy"])


def test_auto_integrator_redoes_a_failed_chunk_with_rk2():
    """integrator "auto": a chunk whose health check fails under the leapfrog is redone, and the run goes
    on, with TVD-RK2 from a kept state at least fallback_steps / 4 before the failure; nothing is lost
    and the totals stay conserved to round-off."""
    # a (made-up) non-positive energy at the first chunk end past step 250
    sc, s, injected, t0 = _auto_box(lambda s, step, inj: s.kdk and not inj and step > 250)
    assert len(injected) == 1 and s.fallback is not None and not s.kdk
    assert 25 <= injected[0] - s.fallback[0] <= 150 and s._redo[0] == 1
    assert "non-positive internal energy" in s.fallback[2]
    assert "TVD-RK2" in s.describe()
    # every fall-back is reported: the log the closing summary prints and the snapshots' count
    from warpsph import io
    assert len(s.fallback_log) == 1 and s.fallback_log[0][0] == injected[0] and s.fallback_log[0][1] == s.fallback[0]
    assert io.snapshot_attrs(s, {})["fallbacks"] == 1 and io.snapshot_attrs(s, {})["fallback_step"] == s.fallback[0]
    assert s.time == sc.t_end
    _conserved(s, t0)


@pytest.mark.parametrize("device", ["cpu", pytest.param("cuda", marks=pytest.mark.skipif(
    not wp.is_cuda_available(), reason="no CUDA device"))])
def test_kept_states_hold_the_state_they_were_taken_at_while_their_buffers_serve_later_ones(monkeypatch, device):
    """integrator "auto" keeps up to six host states, reusing the buffers of the ones it forgets (pinned on a GPU,
    copied without a wait): each kept state still equals, bit for bit, a fresh host copy made when it was taken,
    and a failed chunk is redone from one."""
    from warpsph import driver, integrators
    sc = build_scene(os.path.join(TEST_SCENES, "box.py"), {"n": 10, "dim": 2, "amplitude": 0.3, "t_end": 2.0})
    sc.options.update(integrator="auto", fallback_steps=8)
    s = Solver(sc, device=device)
    s.initialise()
    fresh, buffers = {}, set()
    keep = integrators.safe_point

    def watched(solver):
        keep(solver)
        if solver._safe and solver._safe[-1]["step"] not in fresh:
            fresh[solver._safe[-1]["step"]] = solver.state_numpy()
            buffers.add(id(solver._safe[-1]["bufs"]))
    monkeypatch.setattr(driver, "safe_point", watched)
    while s.time < sc.t_end:
        s.advance_to(min(s.time + 0.05, sc.t_end))  # a chunk each
    assert len(fresh) > integrators.KEPT + 2, "too short a run to reuse the buffers"
    assert len(s._safe) == integrators.KEPT and len(buffers) <= integrators.KEPT + 1
    for sp in s._safe:
        ref = fresh[sp["step"]]
        assert set(sp["data"]) == set(ref)
        for k, v in ref.items():
            assert np.array_equal(sp["data"][k], v), (sp["step"], k)
        assert all(b.pinned == (device == "cuda") for b in sp["bufs"].values())
    injected = _inject_failures(s, lambda s, step, inj: s.kdk and not inj)
    s.advance_to(sc.t_end + 0.3)
    assert len(injected) == 1 and s.fallback is not None and s.time == sc.t_end + 0.3


def test_auto_integrator_goes_further_back_when_the_redo_fails():
    # the leapfrog fails past step 250; the TVD-RK2 redo fails too at its first chunk end: the second redo
    # starts at least fallback_steps (100) before the first failure; a third failure is raised
    first = lambda s, step, inj: (s.kdk and not inj and step > 250) or (not s.kdk and len(inj) == 1)
    sc, s, injected, t0 = _auto_box(first)
    assert len(injected) == 2 and s._redo[0] == 2 and len(s.fallback_log) == 2
    assert injected[0] - s.fallback[0] >= 100
    assert s.time == sc.t_end
    _conserved(s, t0)
    with pytest.raises(SimulationFailure):
        _auto_box(lambda s, step, inj: (s.kdk and not inj and step > 250) or (not s.kdk and len(inj) in (1, 2)))


def test_restart_inside_a_redo_goes_on_with_rk2_and_raises_a_second_failure(tmp_path, monkeypatch):
    """The README's one exception to bit-for-bit restarts: a snapshot written while "auto" redoes a failure with
    TVD-RK2 restarts with TVD-RK2, as the straight run goes on, but without the host states the straight run
    keeps, so a second failure of the redo (which the straight run redoes from further back:
    test_auto_integrator_goes_further_back_when_the_redo_fails) is raised."""
    from warpsph import io
    from warpsph.errors import WarpsphError
    from warpsph.run import run_scene

    params = {"n": 10, "dim": 2, "amplitude": 0.3, "t_end": 4.0}
    sc = build_scene(os.path.join(TEST_SCENES, "box.py"), params)
    sc.options.update(integrator="auto", fallback_steps=100)
    s = Solver(sc, device="cpu")
    s.initialise()
    first = _inject_failures(s, lambda s, step, inj: s.kdk and not inj and step > 250)
    while s.kdk or s.step_count <= first[0]:
        s.advance_to(s.time + 0.05)
    assert s._safe and s._redo[0] == 1  # inside the redo window, with the kept host states
    snap = str(tmp_path / "box_00001.h5")
    io.write_snapshot(snap, s.state_numpy(), io.snapshot_attrs(s, sc.params))

    seen = []
    plain = Solver.sync

    def fail_again(self, progress):
        if not seen:
            seen.append((self.kdk, len(self._safe)))
            self.fail.assign(np.array([1, int(self.step_dev.numpy()[0]), -1, 2], dtype=np.int32))
        return plain(self, progress)
    monkeypatch.setattr(Solver, "sync", fail_again)
    sc2 = build_scene(os.path.join(TEST_SCENES, "box.py"), params)
    sc2.options.update(integrator="auto", fallback_steps=100)
    with pytest.raises((SimulationFailure, WarpsphError), match="non-positive internal energy"):
        run_scene(sc2, str(tmp_path), device="cpu", restart=snap, progress=False)
    assert seen == [(False, 0)]  # TVD-RK2 from the start, no host state to go back to
