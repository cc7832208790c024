"""Time integrators: the kick-drift-kick leapfrog (one evaluation per step), TVD-RK2 (two) and `auto`, the
leapfrog with TVD-RK2 as its safety net (docs/decisions/auto-integrator.md).

One step (every stage is a Warp launch; nothing is copied to the host):
  kdk: choose_dt -> kdk_drift (kick dt/2, drift, predict) [-> wall projection] -> [evaluate] -> kdk_kick
  rk2: choose_dt -> save -> [evaluate] -> rk2_stage1 [-> projection] -> [evaluate] -> rk2_stage2 [-> projection]
then the features' after-step stages, the clock and the health check (kernels/integrate.py).
`auto`: at chunk starts host copies of the state are kept (`safe_point`); a chunk that fails is redone with
TVD-RK2 from one of them (`fall_back`), and every use is reported.
"""
import sys

import warp as wp

from warpsph.domains import global_dt
from warpsph.estimate import SAFE_COPIES as KEPT  # kept states: fallback_steps / 4 apart, fallback_steps back
from warpsph.launches import launch
from warpsph.stages import evaluate


def alloc_stage_copies(s, cap):
    """The integrator's own copies. rk2: x0, v0, e0 hold u^n; kdk: v0, e0 and e1 hold the half-step v, E and
    e (no x0)."""
    s.x0 = wp.zeros(1 if s.kdk else cap, dtype=s.vec, device=s.device)
    s.e1 = wp.zeros(cap if s.kdk else 1, dtype=s.dtype, device=s.device)


def _project(s):
    if s.projection is not None:
        s.projection.run(s, None)


def _after_step(s):
    for stage in s.after_step:
        stage.run(s, None)


def kdk_step(s):
    p, k, dev = s.particles, s.ki, s.device
    sh = [s._shield, p.wn, p.wd, p.m, p.rho]
    dual = s.dtype(s.opts.dual_energy)
    if s._stale:
        # the rates are missing (the start, a state restored without them, fresh work arrays): evaluate afresh
        # (host-side flag, set only between chunks; never inside a captured chunk). The passes between chunks
        # hand the rates on with the particles they keep, make and merge.
        evaluate(s, want_dt=True, switch=False)
        s._stale = False
    if s.comm is not None:
        global_dt(s)
    launch(k.choose_dt, dim=1, inputs=[s.dt_min, s.clock, s.fail, s.step_dev, 1], device=dev)
    launch(k.kdk_drift, dim=p.n, inputs=[s.clock, s.lo, s.period, p.tag, s.acc, s.dedt, s._total, dual] + sh +
           [s.v0, s.e0, s.e1, p.x, p.v, p.e], device=dev)
    _project(s)
    evaluate(s, want_dt=2, switch=True)
    launch(k.kdk_kick, dim=p.n, inputs=[s.clock, p.tag, s.acc, s.dedt, s._total, dual,
                                        s.v0, s.e0, s.e1, p.v, p.e], device=dev)


def rk2_step(s):
    p, k, dev = s.particles, s.ki, s.device
    sh = [s._shield, p.wn, p.wd, p.m, p.rho]
    dual = s.dtype(s.opts.dual_energy)
    if s.comm is not None:
        global_dt(s)
    launch(k.choose_dt, dim=1, inputs=[s.dt_min, s.clock, s.fail, s.step_dev, 0], device=dev)
    launch(k.save, dim=p.n, inputs=[p.x, p.v, p.e, s._total, s.x0, s.v0, s.e0], device=dev)
    evaluate(s, want_dt=False, switch=True)
    launch(k.stage1, dim=p.n, inputs=[s.clock, s.lo, s.period, p.tag, s.acc, s.dedt, s._total, dual] + sh +
           [p.x, p.v, p.e], device=dev)
    _project(s)
    evaluate(s, want_dt=True, switch=False)
    launch(k.stage2, dim=p.n, inputs=[s.clock, s.lo, s.period, p.tag, s.acc, s.dedt, s._total, dual] + sh +
           [s.x0, s.v0, s.e0, p.x, p.v, p.e], device=dev)
    _project(s)


def step(s):
    """One step of the current integrator, the features' after-step stages, the clock and the health check."""
    (kdk_step if s.kdk else rk2_step)(s)
    _after_step(s)
    k, dev = s.ki, s.device
    launch(k.advance_clock, dim=1, inputs=[s.clock, s.step_dev], device=dev)
    p = s.particles
    launch(k.health, dim=p.n, inputs=[p.x, p.v, p.e, p.rho, p.tag, s.step_dev, s.fail], device=dev)


def step_names(s):
    """The launches of one step, from the same stage lists the step runs."""
    ev = [st.name for st in s.evaluation]
    tail = [st.name for st in s.after_step]
    proj = [s.projection.name] if s.projection is not None else []
    if s.kdk:
        return ["choose_dt", "kdk_drift (kick dt/2, drift, predict)"] + proj + ev + ["kdk_kick"] + tail + \
            ["clock", "health"]
    return ["choose_dt", "save"] + ev + ["rk2_stage1"] + proj + ev + ["rk2_stage2"] + proj + tail + ["clock", "health"]


def integrator_text(s):
    if s.fallback is not None:
        return f"TVD-RK2 (two evaluations per step), since step {s.fallback[0]} (the leapfrog failed there)"
    if s.kdk:
        return "kick-drift-kick leapfrog (one evaluation per step)" + (
            "; a failed chunk is redone with TVD-RK2" if s.opts.integrator == "auto" else "")
    return "TVD-RK2 (two evaluations per step)"


def use_rk2(s):
    """Advance with TVD-RK2 from now on (integrator "auto" after a failure; a restart of such a run)."""
    if not s.kdk:
        return
    s.kdk = False
    alloc_stage_copies(s, s.v0.shape[0])  # the size of the other work arrays
    s._ckpt_cap = -1  # the checkpoint no longer carries the leapfrog's rates: size it afresh


def safe_point(s):
    """integrator "auto": keep host copies of the states at chunk starts, at least fallback_steps / 4
    steps apart, reaching fallback_steps back."""
    if not s.kdk:
        # a TVD-RK2 redo well past the failure it redid: the kept states are not needed any more
        if s._safe and s._redo is not None and s.step_count > s._redo[1] + s.opts.fallback_steps:
            _drop(s, len(s._safe))
        return
    gap = max(1, s.opts.fallback_steps // 4)
    if s._safe and s.step_count - s._safe[-1]["step"] < gap:
        return
    clock = s.clock_state()  # before the copies: its host reads wait for the stream, the copies need not
    bufs, data = s._kept.take(s)
    s._safe.append({"data": data, "bufs": bufs, "clock": clock, "stats": dict(s.stats),
                    "last_adapt": s.last_adapt, "step": s.step_count})
    _drop(s, len(s._safe) - KEPT)


def _drop(s, k):
    """Forget the k oldest kept states (none for k <= 0); their buffers serve the next ones."""
    old = s._safe[:max(k, 0)]
    for sp in old:
        s._kept.give_back(sp["bufs"])
    del s._safe[:len(old)]


def fall_back(s, fail_step, reason):
    """integrator "auto": after a failed chunk, go on with TVD-RK2 from a kept state. The first
    failure (of the leapfrog) goes back to the newest state at least fallback_steps / 4 before it;
    a failure of that redo before it has passed the first failure by as much, to the newest state
    at least fallback_steps before the first failure. Returns False where there is nothing left to
    try (the caller raises the failure)."""
    from warpsph.driver import rollback
    if s.opts.integrator != "auto" or not s._safe:
        return False
    if s.kdk:
        level, first = 1, fail_step
        back = max(1, s.opts.fallback_steps // 4)
    elif s._redo is not None and s._redo[0] == 1 and fail_step <= s._redo[1] + s.opts.fallback_steps:
        level, first = 2, s._redo[1]
        back = s.opts.fallback_steps
    else:
        return False
    rollback(s)
    old = [sp for sp in s._safe if first - sp["step"] >= back]
    sp = old[-1] if old else s._safe[0]
    if level == 2 and sp["step"] >= s._redo[2]:
        return False  # no state older than the one the first redo started from
    use_rk2(s)
    s._kept.ready(s)
    s.restore(sp["data"], sp["clock"])
    s.stats = dict(sp["stats"])
    if "adaptivity" in s.features:
        s.features["adaptivity"].last = sp["last_adapt"]
    s._redo = (level, first, sp["step"])
    s.fallback = (s.step_count, s.time, reason)
    why = reason.split(";")[0].split(": ", 1)[-1]
    s.fallback_log.append((int(fail_step), int(s.step_count), why))
    what = "the leapfrog" if level == 1 else "the TVD-RK2 redo"
    if s.comm is None or s.comm.rank == 0:  # every rank falls back together; one line says so
        print(f"warpsph: {what} failed at step {fail_step} ({why}); "
              f"redoing from step {s.step_count}, t = {s.time:.6g}, with TVD-RK2", file=sys.stderr, flush=True)
    return True
