"""What a run's state is and what a restart needs: the particles (warpsph.particles), the integrator's carried
arrays (the leapfrog's pending rates, the dissipation switch's memory) and the clock; and the work arrays the
stages fill in every evaluation.

`state_numpy` / `restore` / `clock_state` are the round trip a snapshot makes (warpsph.io): nothing is
re-evaluated on restore, since the snapshot holds every quantity the next step reads (h, rho, alpha, the
switch memory, the pending dt), so a restarted run continues bit for bit.
"""
import numpy as np
import warp as wp

from warpsph.errors import WarpsphError
from warpsph.kernels.common import sym_t, unpack_sym_numpy
from warpsph.kernels.layout import DT_PREV, T
from warpsph.kernels.records import field_view
from warpsph.particles import host_copy


def initial_fields(scene, opts):
    """The scene's particles as the fields the particle arrays start from (h from rho where h is not given)."""
    P, dim = scene.particles, scene.dim
    n = len(np.asarray(P["m"]))
    fields = {k: P[k] for k in ("x", "v", "m", "e", "id", "tag", "alpha", "ds", "wn", "wd", "vol") if k in P}
    fields["x"] = np.asarray(P["x"], dtype=np.float64).reshape(n, dim)
    fields["v"] = np.asarray(P["v"], dtype=np.float64).reshape(n, dim)
    if "h" in P:
        fields["h"] = P["h"]
    elif "rho" in P:
        fields["h"] = opts.eta * (np.asarray(P["m"]) / np.asarray(P["rho"])) ** (1.0 / dim)
    else:
        raise WarpsphError("initial particles need either h or rho to start the smoothing-length solve")
    if "rho" in P:
        fields["rho"] = P["rho"]
    if "alpha" not in fields:
        fields["alpha"] = opts.alpha_min if opts.switch else opts.alpha_max
    return fields, n


def alloc_work(s, cap):
    """The work arrays of an evaluation (and the integrator's copies), for `cap` particles."""
    from warpsph.integrators import alloc_stage_copies
    from warpsph.launches import forget
    forget()  # the commands recorded with the old work arrays can match no launch again
    dev, d, dt = s.device, s.dim, s.dtype
    sym = sym_t(d, dt)  # symmetric matrices are kept packed (kernels/common.py sym_funcs)
    order2 = s.opts.reconstruction > 1
    packed = s.force_pass == "packed"
    rk = s.krec
    s.rec = wp.zeros((cap if packed else 1, rk.rows), dtype=rk.v4, device=dev)
    if packed:
        # C, de and the Hessian of e live in the records' slots (kernels/records.py field_view): the gradient
        # pass writes them there, for the force pass to read with the rest of a neighbour's record
        s.C, s.de = field_view(s.rec, rk.layout, "C", sym), field_view(s.rec, rk.layout, "de", s.vec)
    else:
        s.C = wp.zeros(cap, dtype=sym, device=dev)
        s.de = wp.zeros(cap, dtype=s.vec, device=dev)
    s.dde = (field_view(s.rec, rk.layout, "dde", sym) if packed and order2 else
             wp.zeros(cap if order2 else 1, dtype=sym, device=dev))
    s.dv = wp.zeros(cap, dtype=s.mat, device=dev)
    s.ddv = wp.zeros((cap, d) if order2 else (1, d), dtype=sym, device=dev)
    s.acc = wp.zeros(cap, dtype=s.vec, device=dev)
    s.dedt = wp.zeros(cap, dtype=dt, device=dev)
    s.vsig = wp.zeros(cap if s.force_pass == "half" else 1, dtype=dt, device=dev)  # the half-pair force pass
    s.v0 = wp.zeros(cap, dtype=s.vec, device=dev)
    s.e0 = wp.zeros(cap, dtype=dt, device=dev)
    alloc_stage_copies(s, cap)
    for f in s.features.values():
        f.alloc(s, cap)
    s._stale = True  # kdk: acc/dedt do not hold the rates of the current state
    s.numden = wp.zeros(cap, dtype=dt, device=dev)
    s.hlim = wp.zeros(cap, dtype=dt, device=dev)
    s._h_env = wp.zeros(cap if s.opts.h_envelope > 0 else 1, dtype=dt, device=dev)
    s.conv = wp.zeros(cap, dtype=wp.int32, device=dev)
    s.s_prev = wp.zeros(cap, dtype=dt, device=dev)


def travelling(s):
    """(object, attribute) of every per-particle array that goes with a particle (state and carried)."""
    p = s.particles
    return [(p, f) for f in p.state_fields] + s.carried()


def state_arrays(s):
    """(name, device array) of every field a state copy holds: the particles' fields, the switch's entropy memory
    and, where the leapfrog has them, its pending rates (its next opening kick), for a bit-for-bit restart."""
    p = s.particles
    out = [(name, getattr(p, name)) for name in p.fields]
    out.append(("entropy_prev", s.s_prev))
    if s.kdk and not s._stale:
        out += [("acc", s.acc), ("dedt", s.dedt)]
    return out


def state_numpy(s):
    n = s.particles.n
    return {name: host_copy(a, n) for name, a in state_arrays(s)}


class KeptStates:
    """Host buffers for the `auto` integrator's kept states (integrators.safe_point), reused from one kept state
    to the next. On a GPU they are pinned, so the copy runs on the device's stream while the host goes on
    launching: a kept state costs no wait (as pageable copies they took 6.8 % of the adaptive DMR's wall on an
    H100, benchmarks/results/run_costs.md). A set is one page-locked block, the fields views of it: page-locking
    costs about a millisecond a call, so one call a set, not one a field. A kept state is read only after the
    failure it redoes has been seen, by a host read that waits for the stream, and `ready` waits once more."""

    ALIGN = 256

    def __init__(self):
        self._free = []

    def take(self, s):
        """(buffers, data): the state's live rows copied into a free set of buffers; data holds views of them."""
        n = s.particles.n
        arrays = state_arrays(s)
        bufs = self._free.pop() if self._free else {}
        if any(name not in bufs or bufs[name].shape[0] < n or bufs[name].dtype != a.dtype for name, a in arrays):
            bufs = self._alloc(arrays)
        data = {}
        for name, a in arrays:
            b = bufs[name]
            if n:
                wp.copy(b, a, count=n)
            data[name] = b.numpy()[:n]
        return bufs, data

    def _alloc(self, arrays):
        """One block holding a buffer of each array's capacity (pinned where the arrays are on a GPU)."""
        sizes = [a.shape[0] * wp.types.type_size_in_bytes(a.dtype) for _, a in arrays]
        offsets = np.cumsum([0] + [-(-b // self.ALIGN) * self.ALIGN for b in sizes])
        pinned = any(a.device.is_cuda for _, a in arrays)
        block = None
        if pinned:
            try:
                block = wp.empty(int(offsets[-1]), dtype=wp.uint8, device="cpu", pinned=True)
            except (RuntimeError, MemoryError):
                pinned = False  # no page-locked memory left: a pageable block (the copies then wait)
        if block is None:
            block = wp.empty(int(offsets[-1]), dtype=wp.uint8, device="cpu")
        bufs = {"": block}  # the block itself, which the views below do not own
        for (name, a), off in zip(arrays, offsets):
            bufs[name] = wp.array(ptr=block.ptr + int(off), dtype=a.dtype, shape=(a.shape[0],), device="cpu",
                                  pinned=pinned)
        return bufs

    def give_back(self, bufs):
        self._free.append(bufs)

    @staticmethod
    def ready(s):
        if s.device.is_cuda:
            wp.synchronize_device(s.device)


def restore(s, data, clock):
    """Restore a state written by warpsph.io (restart) or kept by the auto integrator; `clock` has the keys of
    clock_state (a snapshot's attributes do)."""
    time, step, dt_last = float(clock["time"]), int(clock["step"]), float(clock["dt"])
    dt_prev, last_reorder, dt_next = float(clock["dt_prev"]), int(clock["last_reorder"]), float(clock["dt_next"])
    p = s.particles
    n = len(data["m"])
    if n > p.capacity:
        p.grow(int(n * 1.25) + 32)
    fields = {k: data[k] for k in ("x", "v", "m", "rho", "h", "e", "p", "cs", "alpha", "id", "tag",
                                     "div_v", "ds", "shock", "wn", "wd", "vol") if k in data}
    p.set_numpy(n, **fields)
    # the slots past the restored particles are zeroed, as a reorder leaves them: particles made there later
    # (inflow, splits) must not inherit what a later state (the auto integrator's failed chunk) left in them,
    # such as the switch's entropy memory
    for o, name in travelling(s):
        a = getattr(o, name)
        if a.shape[0] > n:
            a[n:].zero_()
    if s.next_id is not None:
        s.next_id = int(np.max(np.asarray(data["id"]))) + 1
    cap = p.capacity
    s.nb.ensure(cap)
    if s.C.shape[0] < cap:
        alloc_work(s, cap)
    if "entropy_prev" in data:
        sp = s.s_prev.numpy()
        sp[:n] = data["entropy_prev"]
        s.s_prev.assign(sp)
    s._stale = True
    if s.kdk and "acc" in data and "dedt" in data:
        for name in ("acc", "dedt"):
            arr = getattr(s, name).numpy()
            arr[:n] = np.asarray(data[name]).reshape(arr[:n].shape)
            getattr(s, name).assign(arr)
        s._stale = False
    c = s.clock.numpy()
    c[T] = time
    c[DT_PREV] = dt_prev
    s.clock.assign(c)
    s.step_dev.assign(np.array([step], dtype=np.int64))
    s.time, s.step_count, s.dt_last, s.last_reorder = time, step, dt_last, last_reorder
    # the schedule of the passes between chunks, and the next new particle's id (outflow may have
    # removed the largest ids): a restart continues bit for bit
    if "chunk_cap" in clock:
        s._chunk_cap = int(clock["chunk_cap"])
    if "adaptivity" in s.features and "last_adapt" in clock:
        s.features["adaptivity"].last = int(clock["last_adapt"])
    if "driven" in s.features and float(clock.get("last_refill", -1.0)) >= 0:
        s.features["driven"].t_refill = float(clock["last_refill"])
    if s.next_id is not None and int(clock.get("next_id", -1)) >= s.next_id:
        s.next_id = int(clock["next_id"])
    s.dt_min.assign(np.array([dt_next]))
    s.n_halo = 0  # a rank's halo is planned afresh by the next evaluation
    if s.comm is not None:
        s.n_global = int(s.comm.sum(p.n))
    s.update_lists()
    s.check_lists()
    s._initialised = True


def last_refill(s):
    """The time the driven layers were last laid down (-1 where none are refilled or none yet)."""
    f = s.features.get("driven")
    return -1.0 if f is None or f.t_refill is None else float(f.t_refill)


def clock_state(s):
    """The clock and the schedule a restart needs (on several ranks a collective: the next dt is all ranks')."""
    c = s.clock.numpy()
    dt_next = float(s.dt_min.numpy()[0])
    if s.comm is not None:
        dt_next = s.comm.min(dt_next)
    return {"time": float(c[T]), "step": s.step_count, "dt": s.dt_last, "dt_prev": float(c[DT_PREV]),
            "last_reorder": s.last_reorder, "dt_next": dt_next,
            "chunk_cap": s._chunk_cap, "last_adapt": int(s.last_adapt), "last_refill": last_refill(s),
            "next_id": int(s.next_id if s.next_id is not None else -1)}


def derivatives_numpy(s):
    """MI1 correction matrices and the fitted Hessians of v and e as full matrices (host copies):
    C (N, d, d), ddv (N, d, d, d), dde (N, d, d); ddv/dde are zero without the quadratic fit."""
    n, d = s.particles.n, s.dim
    out = {"C": unpack_sym_numpy(s.C.numpy()[:n], d)}
    if s.opts.reconstruction > 1:
        out["ddv"] = unpack_sym_numpy(s.ddv.numpy()[:n], d)
        out["dde"] = unpack_sym_numpy(s.dde.numpy()[:n], d)
    else:
        out["ddv"] = np.zeros((n, d, d, d))
        out["dde"] = np.zeros((n, d, d))
    return out


def totals(s):
    """Mass, momentum and total energy of the fluid particles (float64 sums on the host; over every rank)."""
    d = s.particles.to_numpy(("m", "v", "e", "tag"))
    f = d["tag"] == 0
    m = d["m"][f].astype(np.float64)
    v = d["v"][f].astype(np.float64)
    e = d["e"][f].astype(np.float64)
    out = {"mass": m.sum(), "momentum": (m[:, None] * v).sum(axis=0),
           "energy": float((m * (e + 0.5 * (v * v).sum(axis=1))).sum())}
    if s.comm is not None:
        # the ranks' sums joined in rank order (every rank gets the same figures)
        parts = s.comm.allgather(out)
        out = {k: sum(q[k] for q in parts) for k in out}
    return out
