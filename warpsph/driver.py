"""The driver: advances a solver to a time in chunks of device-resident steps, with a checkpoint on the device
before each chunk and a rollback when a neighbour list overflowed inside it, the `auto` integrator's redo when
a chunk failed, the features' passes between chunks, the failure report and the progress line.

Steps run in chunks; the host reads the clock and the health flags once per chunk. A chunk's length is a
function of the run's own state, never of the wall clock (the cap doubles from 8 up to CHUNK_WORK / N, at most
MAX_CHUNK), so that a run and its restart split into the same chunks and the passes between chunks (open
boundaries, driven layers, reordering, adaptivity) fall on the same steps: bit for bit. On a GPU that is about
one host round trip per second of work, plus one at each output time.
"""
import math
import sys
import time as _time

import numpy as np
import warp as wp

from warpsph.domains import clear_halo, migrate
from warpsph.errors import SimulationFailure
from warpsph.integrators import fall_back, safe_point, step
from warpsph.kernels.integrate import (FAIL_DT, FAIL_E, FAIL_NAN, FAIL_RHO, STATUS_FAIL, STATUS_GRID,
                                       STATUS_MAXCOUNT, STATUS_NCAP, STATUS_NFAIL, STATUS_NPEN, STATUS_NPROJ,
                                       STATUS_NSING, STATUS_STEP, status_kernel)
from warpsph.kernels.layout import DT, DT_PREV, T, T_TARGET
from warpsph.kernels.grid import copy_kernel
from warpsph.launches import capturing, launch
from warpsph.stages import PASS_ORDER, reorder

FAIL_TEXT = {FAIL_RHO: "non-positive density", FAIL_E: "non-positive internal energy (pressure)",
             FAIL_NAN: "NaN or infinite value", FAIL_DT: "time step below the floor"}
MAX_CHUNK = 1024  # steps between host round trips, at most
CAPTURE_MIN = 3  # steps in a chunk from which its step is captured once and replayed
# the backends whose chunks replay a captured step (the `capture` option): the CPU's; CUDA graphs of the step were
# measured and gain nothing there (docs/decisions/step-capture.md)
CAPTURE_DEVICES = ("cpu",)
# particle-steps in one chunk, about a second of work
CHUNK_WORK = {"cpu": 2.0e5, "cuda": 2.0e7}


def chunk_length(s, t_target):
    if s.dt_last <= 0:
        return 1
    est = (t_target - s.time) / s.dt_last
    chunk = int(max(1, min(s._chunk_cap, math.floor(0.9 * est))))
    for f in s.features.values():
        chunk = f.chunk_limit(s, chunk)
    return chunk


def chunk_cap_limit(s):
    work = CHUNK_WORK["cuda" if s.device.is_cuda else "cpu"]
    # all ranks' particles: every rank runs the same chunks, and as many steps in them as one rank alone would
    return int(max(8, min(MAX_CHUNK, work / max(1, s.particle_count))))


def advance_to(s, t_target, progress=None):
    """Advance until time t_target (exactly), in chunks of device-resident steps."""
    if not s._initialised:
        s.initialise()
    c = s.clock.numpy()
    c[T_TARGET] = t_target
    s.clock.assign(c)
    while s.time < t_target:
        if s.comm is not None:
            # particles that left their rank's cells move to their owner (the cut is redone where unbalanced)
            s.imbalance = migrate(s)
        if s.step_count - s.last_reorder >= s.opts.reorder_every:
            reorder(s)
            s.last_reorder = s.step_count
        chunk = chunk_length(s, t_target)
        if s.opts.integrator == "auto":
            safe_point(s)
        checkpoint(s)
        while True:
            if s.nb.reuse:
                s.nb.force()  # each chunk starts from fresh lists: a restart, or a redo, lists the same pairs
            run_steps(s, chunk)
            try:
                synced = s.sync(progress)
            except SimulationFailure as exc:
                # the leapfrog's closing kick is not positivity preserving (TVD-RK2 is wherever
                # forward Euler is): redo with TVD-RK2 from a kept state before the failure (the
                # states just before it are spoiled already), first fallback_steps / 4 back and, if
                # TVD-RK2 fails again, fallback_steps back
                if not fall_back(s, s.step_count, str(exc)):
                    raise
                break
            if synced:
                s._ckpt_spent = True  # the chunk stands: its checkpoint is spare until the next one
                s.stats["particle_steps"] = s.stats.get("particle_steps", 0) + chunk * s.particle_count
                # about one host round trip per second of work: the cap doubles up to CHUNK_WORK / N
                if chunk >= s._chunk_cap:
                    s._chunk_cap = max(s._chunk_cap, min(chunk_cap_limit(s), 2 * s._chunk_cap))
                if s.comm is not None:
                    clear_halo(s)
                # one process, the leapfrog: the lists of the chunk's last evaluation are of the particles as
                # they are now (the closing kick moves nothing), for the first pass to use; any pass ends that
                s._lists_current = s.comm is None and s.kdk
                for name in PASS_ORDER:
                    f = s.features.get(name)
                    if f is not None and f.chunk_pass is not None:
                        f.chunk_pass(s)
                        s._lists_current = False
                s._lists_current = False
                if s.comm is not None:
                    # the passes made and removed particles (outflow, refilled driven layers, splits and merges)
                    s.n_global = int(s.comm.sum(s.particles.n))
                break
            # a neighbour list overflowed inside the chunk: lists were grown; redo the chunk
            rollback(s)


def run_steps(s, chunk):
    """`chunk` steps. With the `capture` option, on one process, on a backend of CAPTURE_DEVICES and for at least
    CAPTURE_MIN steps with no fresh evaluation pending, the step's launches are captured once (Warp's operation
    stream on the CPU) and the capture is replayed: the host packs one step's launches a chunk instead of every
    step's. The host-side state a step reads is the same all through a chunk (the passes that change it run
    between chunks), so the replays launch what the steps would, bit for bit."""
    if s._stale and chunk > 0:
        step(s)  # the first step evaluates afresh: not the chunk's repeated step
        chunk -= 1
    if (chunk < CAPTURE_MIN or s.comm is not None or not s.opts.capture
            or s.device.alias.split(":")[0] not in CAPTURE_DEVICES):
        for _ in range(chunk):
            step(s)
        return
    with capturing(), wp.ScopedCapture(device=s.device, force_module_load=False) as cap:
        step(s)
    for _ in range(chunk):
        wp.capture_launch(cap.graph)


def checkpoint(s):
    """Copy the step state on the device (cheap next to a chunk of steps), for rollback."""
    p = s.particles
    names = [(p, n) for n in p.state_fields] + s.carried() + [
        (s, "clock"), (s, "step_dev"), (s, "dt_min"), (s, "fail"), (s, "nsing"), (s, "npen"), (s, "nproj")]
    if s._ckpt is None or s._ckpt_cap != p.capacity:
        s._ckpt = [wp.empty_like(getattr(o, n)) for o, n in names]
        s._ckpt_cap = p.capacity
    s._ckpt_names = names
    s._ckpt_of = {(id(o), n): a for (o, n), a in zip(names, s._ckpt)}
    for i, (o, n) in enumerate(names):
        _copy(getattr(o, n), s._ckpt[i], s.device)
    s._ckpt_host = (s.time, s.step_count, s.dt_last, dict(s.stats), s._stale)
    s._ckpt_spent = False
    s.nb.maxcount.zero_()


def _copy(src, dst, device):
    """A whole-array device copy through a recorded launch (less host time than `wp.copy`)."""
    if src.ndim == 1:
        launch(copy_kernel(src.dtype), dim=src.shape[0], inputs=[src, dst], device=device)
    else:
        wp.copy(dst, src)


def rollback(s):
    if s._ckpt_spent:
        raise RuntimeError("internal: a rollback to a device checkpoint that served as scratch since")
    for i, (o, n) in enumerate(s._ckpt_names):
        _copy(s._ckpt[i], getattr(o, n), s.device)
    s.time, s.step_count, s.dt_last, stats, s._stale = s._ckpt_host
    s.stats = dict(stats)
    s.nb.maxcount.zero_()
    s.nfail.zero_()
    s.ncap.zero_()
    s.rollbacks += 1


def sync(s, progress):
    """Read the clock and health flags (one host round trip per chunk: the status block, one copy). Returns False
    when a neighbour list overflowed during the chunk (its lists are grown; the caller rolls back)."""
    nc = s.clock.shape[0]
    nb = s.nb
    launch(status_kernel(), dim=1, inputs=[s.clock, s.step_dev, s.fail, s.nsing, s.ncap, s.nfail, s.npen, s.nproj,
                                           nb.status, nb.maxcount, s.status_block], device=s.device)
    blk = s.status_block.numpy()
    b = blk[nc:]
    over = s.check_lists(read=(int(b[STATUS_GRID]), int(b[STATUS_MAXCOUNT])))
    comm = s.comm
    if comm is not None:
        over = comm.any(over)  # every rank redoes the chunk where one rank's lists overflowed
    if over:
        return False
    c = blk[:nc]
    s.time = float(c[T])
    step_now = int(b[STATUS_STEP])
    if step_now > s.step_count:
        s.dt_last = float(c[DT])
        # the last real step's dt, for the progress line (steps past an output time have dt = 0)
        s.dt_shown = float(c[DT_PREV]) if c[DT_PREV] > 0 else s.dt_last
    s.step_count = step_now
    fail = [int(v) for v in b[STATUS_FAIL:STATUS_FAIL + 4]]
    walls = s.walls is not None
    counts = np.array([int(b[STATUS_NSING]), int(b[STATUS_NSING + 1]), int(b[STATUS_NCAP]), int(b[STATUS_NFAIL])] + (
        [int(b[STATUS_NPEN]), int(b[STATUS_NPROJ])] if walls else []), dtype=np.int64)
    if comm is not None:
        counts = comm.sum(counts)
    s.stats["nsing"] = int(counts[0])
    s.stats["nfit"] = int(counts[1])
    s.stats["h_capped"] = max(s.stats["h_capped"], int(counts[2]))
    if walls:
        s.stats["penetrations"] = int(counts[4])
        s.stats["wall_projections"] = int(counts[5])
    s.ncap.zero_()
    nf = int(counts[3])
    if nf:
        s.stats["h_unconverged"] += nf
        s.nfail.zero_()
    if comm is not None:
        # a failure on any rank stops them all, with the message of the earliest (the failed rank's own words)
        got = comm.allgather((int(fail[1]), str(failure(s, fail))) if fail[0] else None)
        bad = [(g[0], r, g[1]) for r, g in enumerate(got) if g is not None]
        if bad:
            at, r, msg = min(bad)
            raise SimulationFailure(f"{msg} (on rank {r} of {comm.size})")
    elif fail[0]:
        raise failure(s, fail)
    if progress is not None:
        progress(s)
    return True


def failure(s, fail):
    step_at, idx, reason = int(fail[1]), int(fail[2]), int(fail[3])
    p = s.particles
    msg = [f"simulation failed at step {step_at}, t = {s.time:.6g}: {FAIL_TEXT.get(reason, 'unknown')}"]
    if s.fallback is not None:
        msg.append(f"TVD-RK2 had taken over from the leapfrog at step {s.fallback[0]}, t = {s.fallback[1]:.6g}")
    if reason == FAIL_DT:
        msg.append(f"time step fell below dt_floor = {s.opts.dt_floor:g}")
    if idx >= 0:
        d = p.to_numpy(("x", "v", "rho", "e", "p", "h", "id", "m"))
        msg.append(f"particle id {int(d['id'][idx])} at x = {d['x'][idx].tolist()}: rho = {float(d['rho'][idx])!r}, "
                   f"e = {float(d['e'][idx])!r}, p = {float(d['p'][idx])!r}, v = {d['v'][idx].tolist()}, "
                   f"h = {float(d['h'][idx])!r}")
        msg.append(failure_context(s, idx, d))
        bad = np.nonzero(~((d["rho"] > 0) & (d["e"] > 0) & np.isfinite(d["e"]) &
                           np.all(np.isfinite(d["x"]), axis=1) & np.all(np.isfinite(d["v"]), axis=1)))[0]
        if bad.size:
            msg.append(f"{bad.size} particle(s) bad; ids {[int(i) for i in d['id'][bad[:10]]]}")
    return SimulationFailure("; ".join(msg))


def failure_context(s, idx, d):
    """Where the failing particle sits (the nearest body, in its own spacings) and which rate of the last
    evaluation drove it: the acceleration (dt |a| against the sound speed) or the energy equation (dt |de/dt|
    against e), with its neighbour count."""
    out = []
    x = d["x"][idx]
    spacing = float(d["m"][idx] / d["rho"][idx]) ** (1.0 / s.dim) if d["rho"][idx] > 0 else float(d["h"][idx])
    if s.walls is not None:
        name, dist = s.walls.nearest(x)
        side = "inside" if dist < 0 else "from"
        out.append(f"{abs(dist):.3g} ({abs(dist) / spacing:.2g} spacings) {side} body {name!r}")
    a = s.acc.numpy()[idx].reshape(-1)
    v = d["v"][idx].reshape(-1)
    dedt = float(s.dedt.numpy()[idx]) - (float(np.dot(v, a)) if s._total else 0.0)
    # the steps after a failure in its chunk are no-ops (dt = 0): the ratios take the last real step's dt
    dt = s.dt_last or getattr(s, "dt_shown", 0.0)
    gamma = s.scene.gamma
    cs = math.sqrt(max(gamma * (gamma - 1.0) * abs(float(d["e"][idx])), 0.0))
    ra = dt * float(np.linalg.norm(a)) / max(cs, 1e-300)
    re = dt * abs(dedt) / max(abs(float(d["e"][idx])), 1e-300)
    term = "the energy equation" if re >= ra else "the acceleration"
    out.append(f"driven by {term}: |dv/dt| = {float(np.linalg.norm(a)):.4g} (dt |a| / c = {ra:.3g}), "
               f"de/dt = {dedt:.4g} (dt |de/dt| / |e| = {re:.3g}), {int(s.nb.count.numpy()[idx])} neighbours")
    return "; ".join(out)


def progress_printer(stream=None, every=2.0):
    """A progress callback: one line at most every `every` seconds of wall time."""
    stream = sys.stderr if stream is None else stream
    state = {"t0": _time.time(), "last": 0.0, "ref": None}

    def cb(solver, force=False):
        now = _time.time()
        t, tend = solver.time, solver.scene.t_end
        frac = t / tend if tend > 0 else 1.0
        if state["ref"] is None:
            # the rate is measured from the first chunk's end on: the kernel builds and the first chunk's
            # set-up before it would inflate the first estimates many times over
            state["ref"] = (now, frac)
        if not force and now - state["last"] < every:
            return
        state["last"] = now
        wall = now - state["t0"]
        t_ref, f_ref = state["ref"]
        eta = (now - t_ref) * (1 - frac) / (frac - f_ref) if frac > f_ref and now > t_ref else float("nan")
        st = solver.stats
        extra = ""
        if "splits" in st:
            extra += f"  splits {st['splits']} merges {st['merges']}"
        if "inflow" in st:
            extra += f"  in {st['inflow']} out {st['outflow']}"
        if st.get("penetrations"):
            extra += f"  WALL PENETRATIONS {st['penetrations']}"
        comm = getattr(solver, "comm", None)
        if comm is not None:
            extra += f"  ranks {comm.size} imbalance {solver.imbalance:.2f}"
        eta_text = f"ETA {eta:.1f} s" if math.isfinite(eta) else "ETA -"
        stream.write(f"t = {t:.5g} / {tend:g}  step {solver.step_count}  dt {getattr(solver, 'dt_shown', solver.dt_last):.3e}  "
                     f"N {solver.n_global if comm is not None else solver.particles.n}{extra}  wall {wall:.1f} s  {eta_text}\n")
        stream.flush()

    return cb
