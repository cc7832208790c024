"""Solver: builds the stage list a scene needs and advances it on the device, with TVD-RK2 (two
evaluations per step, the default) or a kick-drift-kick leapfrog (one evaluation per step).

One step (every stage below is a Warp launch; nothing is copied to the host):
  rk2: choose_dt -> save -> [evaluate] -> rk2_stage1 -> [evaluate] -> rk2_stage2 -> clock -> health
  kdk: choose_dt -> kdk_drift -> [evaluate] -> kdk_kick -> clock -> health
  evaluate = neighbours (cell sort + lists) -> density (Newton for h, summation density)
             -> gradients (MI1 C, dv, de; EOS; dissipation switch; Hessians by a quadratic fit when
             the reconstruction is quadratic) -> forces (MI1 momentum/energy, dissipation, dt limit)
Steps run in chunks; the host reads the clock and the health flags once per chunk (chunks grow up
to 1024 steps while they take under half a second, so on a GPU there is about one round trip per
second of work, plus one at each output time).
"""
import math
import sys
import time as _time

import numpy as np
import warp as wp

from warpsph.errors import SimulationFailure, WarpsphError
from warpsph.kernels.common import SUPPORT, mat_t, sym_t, unpack_sym_numpy, vec_t
from warpsph.kernels.density import density_kernels
from warpsph.kernels.forces import force_kernels
from warpsph.kernels.gradients import gradient_kernels
from warpsph.kernels.adapt import adapt_kernels, merge_factor, split_factor
from warpsph.kernels.open import open_kernels
from warpsph.kernels.walls import FAR, wall_kernels
from warpsph.kernels.integrate import (DT, DT_FLOOR, DT_MAX, DT_PREV, FAIL_DT, FAIL_E, FAIL_NAN, FAIL_RHO, T,
                                       T_TARGET, integrate_kernels)
from warpsph.neighbors import NeighborSearch
from warpsph.particles import TAG_DRIVEN, Particles

FAIL_TEXT = {FAIL_RHO: "non-positive density", FAIL_E: "non-positive internal energy (pressure)",
             FAIL_NAN: "NaN or infinite value", FAIL_DT: "time step below the floor"}
GROW = 1.1  # particle arrays are sized (and regrown) to this factor over the live count


def initial_capacity(scene, n):
    """The particle arrays' starting size for n particles. The count is fixed unless particles are created
    (splits, inflow); then the headroom is GROW, and more is added when needed, so it is kept small: device
    memory per particle includes it (issue 7: <= 1 kB in 3D)."""
    return int(n * (GROW if (scene.open is not None or scene.options.adapt) else 1.02)) + 32
LIST_FIT = 1.25  # neighbour lists hold this factor over the largest count seen (overflow: rollback, regrow)
MAX_CHUNK = 1024  # steps between host round trips, at most (the cap doubles from 8 up to CHUNK_WORK / N)
# particle-steps in one chunk, about a second of work: the chunk length is a function of the run's own state,
# never of the wall clock, so that a run and its restart split into the same chunks (the open-boundary,
# driven-layer, reorder and adaptivity passes between chunks then fall on the same steps: bit for bit)
CHUNK_WORK = {"cpu": 2.0e5, "cuda": 2.0e7}


def resolve_device(device):
    import warpsph
    warpsph.init_warp()
    if isinstance(device, str) and device.startswith("cuda") and not wp.is_cuda_available():
        # asked without a driver, Warp prints raw CUDA errors before it raises: answer first
        raise WarpsphError(f"unknown or unavailable device {device!r}: no CUDA device or driver on this machine; "
                           f"available: {', '.join(str(d) for d in wp.get_devices())}")
    try:
        if device in (None, "", "auto"):
            return wp.get_device("cuda" if wp.is_cuda_available() else "cpu")
        return wp.get_device(device)
    except Exception as exc:  # Warp raises RuntimeError/ValueError for unknown devices
        names = [str(d) for d in wp.get_devices()]
        raise WarpsphError(f"unknown or unavailable device {device!r}; available: {', '.join(names)}") from None


class Solver:
    def __init__(self, scene, device=None, precision=None):
        scene.validate()
        self.scene = scene
        self.opts = opts = scene.options
        if precision is not None:
            opts.precision = precision
            opts.validate()
        self.device = resolve_device(device)
        self.dim = dim = scene.dim
        self.kdk = opts.integrator in ("kdk", "auto")
        self.fallback = None  # "auto": (step, time, reason) where the leapfrog failed and TVD-RK2 took over
        self._safe = []       # "auto": host copies of earlier states to redo a failure from (_safe_point)
        self._redo = None     # "auto": (level, first failed step, step redone from) after a fall-back
        self.fallback_log = []  # "auto": one (failed step, step redone from, reason) per fall-back, for the summary
        P = scene.particles
        n = len(np.asarray(P["m"]))
        cap = initial_capacity(scene, n)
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
        self.walls = scene.walls
        if self.walls is not None:
            tag = np.asarray(P.get("tag", np.zeros(n, dtype=np.int32)))
            wd = np.asarray(P.get("wd", np.zeros(n)), dtype=np.float64).copy()
            wd[tag != 1] = FAR
            fields["wd"] = wd
            # the ghosts' h is held to half the ghost layer's depth (kernels/walls.py update)
            deep = wd[tag == 1]
            self._ghost_hmax = 0.5 * float(np.abs(deep).max()) if deep.size else FAR
            fields.setdefault("vol", np.zeros(n))
        self.particles = Particles.from_numpy(dim, opts.precision, self.device, capacity=cap,
                                              walls=self.walls is not None, **fields)
        self.dtype = self.particles.dtype
        self.vec = vec_t(dim, self.dtype)
        self.mat = mat_t(dim, self.dtype)
        self.period = self.vec(*scene.period)
        self.lo = self.vec(*[lo for lo, _ in scene.domain])
        extent = [hi - lo for lo, hi in scene.domain]
        h0 = float(np.median(np.asarray(fields["h"], dtype=np.float64)))
        self.nb = NeighborSearch(dim, self.dtype, cap, scene.period, [lo for lo, _ in scene.domain], extent,
                                 h0, skin=opts.skin, kmax=opts.kmax or None, device=self.device)
        self._alloc_work(cap)
        fm = bool(opts.fast_math) and self.dtype == wp.float32 and self.device.is_cuda
        self.kd = density_kernels(dim, self.dtype, opts.kernel, fm)
        self.kg = gradient_kernels(dim, self.dtype, opts.kernel, opts.reconstruction, fm)
        self.kf = force_kernels(dim, self.dtype, opts.kernel, opts.reconstruction, fm)
        self.ki = integrate_kernels(dim, self.dtype)
        if self.walls is not None:
            self.kw = wall_kernels(dim, self.dtype, opts.kernel)
            self._wall_geo = self.walls.device_data(self.device)
        self._shield = self.dtype(opts.shield if self.walls is not None else 0.0)
        self.npen = wp.zeros(1, dtype=wp.int32, device=self.device)
        self.nproj = wp.zeros(1, dtype=wp.int32, device=self.device)
        self.stats = {"nsing": 0, "h_unconverged": 0, "h_capped": 0, "penetrations": 0}
        self.adapt = bool(opts.adapt)
        if self.adapt:
            self.ka = adapt_kernels(dim, self.dtype, opts.kernel)
            tag0 = np.asarray(P.get("tag", np.zeros(n, dtype=np.int32)))
            vol0 = np.asarray(P["m"], dtype=np.float64)[tag0 == 0] / np.asarray(
                P.get("rho", np.ones(n)), dtype=np.float64)[tag0 == 0]
            spacing = float(np.median(vol0) ** (1.0 / dim))
            self.ds_max = opts.ds_max or spacing
            self.ds_min = opts.ds_min or 0.5 * self.ds_max
            # the lightest daughter a split may leave (kernels/adapt.py): a particle at the merge threshold of
            # ds_min in the thinnest gas at the start, or the lightest particle at the start if lighter
            fl = (tag0 == 0) | (tag0 == 4)
            rho0 = np.asarray(P.get("rho", np.ones(n)), dtype=np.float64)
            m0 = np.asarray(P["m"], dtype=np.float64)
            self._m_floor = 0.999 * min(merge_factor(opts.merge_factor) * float(rho0[fl].min()) * self.ds_min ** dim,
                                        float(m0[fl].min())) if fl.any() else 0.0
            if self.ds_min > self.ds_max:
                raise WarpsphError(f"ds_min = {self.ds_min} exceeds ds_max = {self.ds_max}")
            # the graded band is (ds_max - ds_min) / (c_r - 1) wide; a pass reaches at least the
            # kernel support of the finest particles, 2 eta ds_min
            band = (self.ds_max - self.ds_min) / (opts.c_r - 1.0)
            self._grade_passes = int(math.ceil(band / (SUPPORT * opts.eta * self.ds_min))) + 1
            self._dmin = wp.zeros(1, dtype=self.dtype, device=self.device)
            self.stats.update({"splits": 0, "merges": 0})
            self._ncrowd = wp.zeros(1, dtype=wp.int32, device=self.device)
            self.last_adapt = 0
            self.particles.ds.fill_(self.dtype(self.ds_max))
            # the walls that local adaptivity refines next to (a placeholder when it is off)
            self._refine_geo, self._refine_dist = (wp.zeros(1, dtype=wp.vec4d, device=self.device), 0,
                                                   wp.uint64(0), None), 0.0
            if opts.body_distance and self.walls is not None:
                self._refine_dist = float(opts.body_distance)
                self._refine_geo = (self.walls.subset(opts.refine_bodies).device_data(self.device)
                                    if opts.refine_bodies else self._wall_geo)
            elif opts.refine_bodies:
                raise WarpsphError(f"solver option refine_bodies={opts.refine_bodies!r}: the scene has no walls")
            boxes = opts.boxes(dim)
            self._nbox = len(boxes)
            self._boxes = wp.array([c for b in boxes for c in b] if boxes else [[0.0] * dim], dtype=self.vec,
                                   device=self.device)
        self.open = scene.open
        if self.open is not None:
            lo, hi = self.open.planes(dim)
            self._out_lo, self._out_hi = self.vec(*lo), self.vec(*hi)
            ra = self.open.remove_after
            self._rm_lo = self.vec(*[v - ra for v in lo])
            self._rm_hi = self.vec(*[v + ra for v in hi])
            inl = self.open.inlet
            self._x_in = self.dtype(inl.x if inl is not None else -1e30)
            if inl is not None:
                self._template = wp.array(np.asarray(inl.template, dtype=np.float64), dtype=self.vec,
                                          device=self.device)
                self._template_vol = wp.array(inl.volumes(self.dim), dtype=self.dtype, device=self.device)
                self._template_h = wp.array(inl.lengths(), dtype=self.dtype, device=self.device)
                self._inlet_off = inl.min_offset()
                self._inlet_hmax = float(inl.lengths().max())
            self._tail = wp.zeros(1, dtype=self.dtype, device=self.device)
            self.stats.update({"inflow": 0, "outflow": 0})
        self.driven = scene.driven
        if self.driven is not None and self.driven.box is not None:
            self._box_lo = self.vec(*[lo for lo, _ in self.driven.box])
            self._box_hi = self.vec(*[hi for _, hi in self.driven.box])
        refill = self.driven is not None and self.driven.refill is not None
        if refill:
            self.stats.update({"refills": 0})
        if self.adapt or self.open is not None or refill:
            # particles are created and removed: prefix-sum compaction and fresh ids
            self.kc = open_kernels(dim, self.dtype)
            self._cnt = wp.zeros(1, dtype=wp.int32, device=self.device)
            self.next_id = int(np.max(self.particles.id.numpy()[:n])) + 1
        self.clock = wp.zeros(7, dtype=wp.float64, device=self.device)
        self.step_dev = wp.zeros(1, dtype=wp.int64, device=self.device)
        self.fail = wp.zeros(4, dtype=wp.int32, device=self.device)
        self.nsing = wp.zeros(2, dtype=wp.int32, device=self.device)
        self.nfail = wp.zeros(1, dtype=wp.int32, device=self.device)
        self.ncap = wp.zeros(1, dtype=wp.int32, device=self.device)
        # periodic axes: the search radius must stay below half the shortest period
        periods = [L for L in scene.period if L > 0]
        self.h_cap = min(periods) / (2.0 * SUPPORT * opts.skin) * 0.98 if periods else 1e30
        if opts.h_max and opts.h_max < self.h_cap:
            self.h_cap = opts.h_max
        self.dt_min = wp.zeros(1, dtype=self.dtype, device=self.device)
        c = np.zeros(7)
        c[DT_FLOOR] = opts.dt_floor
        c[DT_MAX] = opts.dt_max if math.isfinite(opts.dt_max) else 1e300
        c[T_TARGET] = 1e300  # no target yet: nothing is a no-op step
        c[T] = scene.t_start
        self.clock.assign(c)
        self.time = float(scene.t_start)
        self.step_count = 0
        self.last_reorder = -10 ** 9
        self.dt_last = 0.0
        self.rollbacks = 0
        self._chunk_cap = 8
        self._initialised = False
        self._total = 1 if opts.energy == "total" else 0

    # ------------------------------------------------------------------ set-up
    def _alloc_work(self, cap):
        dev, d, dt = self.device, self.dim, self.dtype
        sym = sym_t(d, dt)  # symmetric matrices are kept packed (kernels/common.py sym_funcs)
        self.C = wp.zeros(cap, dtype=sym, device=dev)
        self.dv = wp.zeros(cap, dtype=self.mat, device=dev)
        self.de = wp.zeros(cap, dtype=self.vec, device=dev)
        order2 = self.opts.reconstruction > 1
        self.ddv = wp.zeros((cap, d) if order2 else (1, d), dtype=sym, device=dev)
        self.dde = wp.zeros(cap if order2 else 1, dtype=sym, device=dev)
        self.acc = wp.zeros(cap, dtype=self.vec, device=dev)
        self.dedt = wp.zeros(cap, dtype=dt, device=dev)
        self.v0 = wp.zeros(cap, dtype=self.vec, device=dev)
        self.e0 = wp.zeros(cap, dtype=dt, device=dev)
        self._alloc_stage_copies(cap)
        self.vshift = wp.zeros(cap if (self.opts.adapt and self.opts.shift) else 1, dtype=self.vec, device=dev)
        self._stale = True  # kdk: acc/dedt do not hold the rates of the current state
        self.numden = wp.zeros(cap, dtype=dt, device=dev)
        self.hlim = wp.zeros(cap, dtype=dt, device=dev)
        self._h_env = wp.zeros(cap if self.opts.h_envelope > 0 else 1, dtype=dt, device=dev)
        self.conv = wp.zeros(cap, dtype=wp.int32, device=dev)
        self.s_prev = wp.zeros(cap, dtype=dt, device=dev)

    def _alloc_stage_copies(self, cap):
        """The integrator's own copies. rk2: x0, v0, e0 hold u^n; kdk: v0, e0 and e1 hold the
        half-step v, E and e (no x0)."""
        self.x0 = wp.zeros(1 if self.kdk else cap, dtype=self.vec, device=self.device)
        self.e1 = wp.zeros(cap if self.kdk else 1, dtype=self.dtype, device=self.device)

    def stage_names(self):
        ev = ["neighbours", "density"] + (["h envelope, density at it"] if self.opts.h_envelope > 0 else []) + \
            (["driven boundary"] if self.driven is not None else []) + \
            (["walls (ghosts, wall distance)"] if self.walls is not None else []) + \
            (["prune lists"] if self.opts.prune else []) + \
            ["gradients+hessian" if self.opts.reconstruction > 1 else "gradients", "forces"]
        tail = ["open boundaries (inlet -> fluid, fluid -> outlet)"] if self.open is not None else []
        if self.driven is not None and self.driven.box is not None:
            tail.append("driven layers <-> fluid")
        if self.adapt and self.opts.shift:
            tail = ["shock-limited shifting"] + tail
        proj = ["wall projection"] if self.walls is not None and self.opts.shield > 0 else []
        if self.kdk:
            steps = ["choose_dt", "kdk_drift (kick dt/2, drift, predict)"] + proj + ev + ["kdk_kick"] + tail + \
                ["clock", "health"]
        else:
            steps = ["choose_dt", "save"] + ev + ["rk2_stage1"] + proj + ev + ["rk2_stage2"] + proj + tail + \
                ["clock", "health"]
        if self.open is not None:
            steps.append("| each chunk: remove outflow (compaction), emit inflow layers")
        if self.driven is not None and self.driven.refill is not None:
            steps.append("| each chunk: lay the driven layers down afresh")
        if self.adapt:
            o = self.opts
            parts = (["shock indicator"] if o.adapt_shock else []) + (["body distance" + (f" ({o.refine_bodies})" if o.refine_bodies else "")] if o.body_distance else []) \
                + ["reference spacing + grading"] + (["merge + compaction"] if o.adapt_merge else []) + \
                (["split"] if o.adapt_split else [])
            steps.append(f"| every {o.adapt_every} steps: " + " -> ".join(parts))
        return steps

    def _integrator_text(self):
        if self.fallback is not None:
            return f"TVD-RK2 (two evaluations per step), since step {self.fallback[0]} (the leapfrog failed there)"
        if self.kdk:
            return "kick-drift-kick leapfrog (one evaluation per step)" + (
                "; a failed chunk is redone with TVD-RK2" if self.opts.integrator == "auto" else "")
        return "TVD-RK2 (two evaluations per step)"

    def describe(self, particles=None, device=None):
        """The run in a few lines; `particles` and `device` stand in for this solver's own where it was built on
        a subset of the scene (warpsph.estimate)."""
        s = self.scene
        lines = [f"scene      {s.name}", f"dim        {s.dim}", f"particles  {particles or self.particles.n}",
                 f"device     {device or self.device}", f"precision  {self.opts.precision}",
                 f"kernel     {self.opts.kernel} (eta = {self.opts.eta})",
                 f"gamma      {s.gamma}", f"t_end      {s.t_end}",
                 f"integrator {self._integrator_text()}",
                 f"outputs    {len(s.output_times())} ({', '.join(f'{t:g}' for t in s.output_times()[:6])}"
                 f"{', ...' if len(s.output_times()) > 6 else ''})",
                 "stages     " + " -> ".join(self.stage_names())]
        return "\n".join(lines)

    def initialise(self, max_outer=40):
        """Converge h and density on the initial particles, evaluate EOS, derivatives and dt."""
        p = self.particles
        for _outer in range(max_outer):
            self.nb.update(p.x, p.h, p.n)
            while self._check_lists():  # never work on truncated lists
                pass
            self.nfail.zero_()
            self._density()
            if int(self.nfail.numpy()[0]) == 0:
                break
        else:
            raise WarpsphError(f"smoothing length did not converge on the initial particles "
                               f"({int(self.nfail.numpy()[0])} particles left): check spacing and masses")
        self._fit_lists()
        if self.scene.pressure_from_initial_density and "p" in self.scene.particles:
            self._set_energy_from_pressure()
        self._evaluate(want_dt=True, switch=False, rebuild=False, init_switch=True)
        self._stale = False
        self.nfail.zero_()
        self._initialised = True

    def _set_energy_from_pressure(self):
        p = self.particles
        order = p.id.numpy()[: p.n]
        target = np.asarray(self.scene.particles["p"], dtype=np.float64)
        ids = np.asarray(self.scene.particles.get("id", np.arange(len(target))))
        lookup = np.empty(int(ids.max()) + 1)
        lookup[ids] = target
        rho = p.rho.numpy()[: p.n].astype(np.float64)
        tag = p.tag.numpy()[: p.n]
        e = p.e.numpy()[: p.n].astype(np.float64)
        fluid = tag == 0
        e[fluid] = lookup[order][fluid] / ((self.scene.gamma - 1.0) * rho[fluid])
        p.set_numpy(p.n, e=e)

    def _fit_lists(self):
        """Size the neighbour lists to LIST_FIT x the largest count seen; a chunk that overflows them is
        rolled back and redone with larger lists (see advance_to)."""
        if self.opts.kmax:
            return
        _, mc = self.nb.check()
        fit = int(mc * LIST_FIT) + 8
        if fit < self.nb.kmax:
            self.nb.ensure(self.particles.capacity, kmax=fit)
            self.nb.update(self.particles.x, self.particles.h, self.particles.n)

    def _check_lists(self):
        st, mc = self.nb.check()
        if st:
            raise WarpsphError(self.nb.status_message(st))
        if mc > self.nb.kmax:
            # grow the lists and rebuild; this is rare (set-up or strong compression). At most 2x per
            # retry: once a list has overflowed, later counts in that chunk come from a corrupted state
            self.nb.ensure(self.particles.capacity, kmax=int(min(mc, 2 * self.nb.kmax) * 1.2) + 8)
            self.nb.update(self.particles.x, self.particles.h, self.particles.n)
            return True
        return False

    # ------------------------------------------------------------------ stages
    def _density(self):
        p, o, dev = self.particles, self.opts, self.device
        wp.launch(self.kd.copy_h, dim=p.n, inputs=[p.h, p.tag, self.hlim, self.conv], device=dev)
        iters = o.h_iterations
        for it in range(iters):
            final = 1 if (it == iters - 1) else 0
            wp.launch(self.kd.newton, dim=p.n,
                      inputs=[p.x, p.m, self.nb.nbr, self.nb.count, self.period, self.dtype(o.eta), self.hlim,
                              self.dtype(o.skin), self.dtype(o.h_tol), final, self.clock, self.dtype(self.h_cap),
                              self.ncap, 1 if (o.ghost_volume_count and self.walls is not None) else 0, p.tag, p.vol,
                              p.h, p.rho, self.numden, self.conv, self.nfail], device=dev)
        if o.h_envelope > 0 and self._initialised:
            # the upper envelope of h over the fluid neighbours, then the density at that h (kernels/density.py).
            # Not while the initial h is solved: the Newton passes there must converge from the envelope-free h.
            src, dst = p.h, self._h_env
            for _ in range(o.h_envelope_passes):
                wp.launch(self.kd.envelope, dim=p.n, inputs=[p.x, src, self.nb.nbr, self.nb.count, self.period,
                                                             self.dtype(o.h_envelope), self.hlim, self.dtype(o.skin),
                                                             self.dtype(self.h_cap), p.tag, dst], device=dev)
                src, dst = dst, src
            if src is not p.h:
                wp.copy(p.h, src, count=p.n)
            wp.launch(self.kd.rho_at_h, dim=p.n, inputs=[p.x, p.m, p.h, self.nb.nbr, self.nb.count, self.period,
                                                         p.tag, p.rho, self.numden], device=dev)

    def _gradients(self, switch, init_switch=False):
        p, o = self.particles, self.opts
        do_sw = 2 if init_switch else (1 if (switch and o.switch) else 0)
        wp.launch(self.kg.first, dim=p.n,
                  inputs=[p.x, p.v, p.e, p.m, p.rho, p.h, self.nb.nbr, self.nb.count, self.period,
                          self.dtype(self.scene.gamma), self.C, self.dv, self.de, p.div_v, p.p, p.cs, self.ddv,
                          self.dde, self.nsing,
                          do_sw, self.clock, self.s_prev, p.alpha, self.dtype(o.alpha_min),
                          self.dtype(o.alpha_max), self.dtype(o.l0), self.dtype(o.l1), self.dtype(o.decay)],
                  device=self.device)

    def _forces(self, want_dt):
        p, o = self.particles, self.opts
        if want_dt:
            wp.launch(self.ki.reset_dt, dim=1, inputs=[self.dt_min, self.clock], device=self.device)
        wp.launch(self.kf.mi1, dim=p.n,
                  inputs=[p.x, p.v, p.e, p.m, p.rho, p.h, p.p, p.cs, p.alpha, self.C, self.dv, self.de,
                          self.ddv, self.dde, self.nb.nbr, self.nb.count, self.period,
                          self.dtype(o.beta), self.dtype(o.alpha_u), self.dtype(o.eps), self.dtype(o.eta_crit),
                          self.dtype(o.eta_fold), self.dtype(o.cfl), int(want_dt), self._total, self.clock,
                          p.tag, self.acc, self.dedt, self.dt_min], device=self.device)

    def _evaluate(self, want_dt, switch, rebuild=True, init_switch=False):
        p = self.particles
        if rebuild:
            self.nb.update(p.x, p.h, p.n)
        self._density()
        if self.driven is not None:
            self.driven.state(self)
        if self.walls is not None:
            self._walls()
        if self.opts.prune:
            self.nb.prune(p.x, p.h, p.n)
        self._gradients(switch, init_switch)
        self._forces(want_dt)

    def _project(self):
        if self.walls is None or self.opts.shield <= 0:
            return
        p = self.particles
        seg, nseg, mesh, _ = self._wall_geo
        wp.launch(self.kw.project, dim=p.n, inputs=[p.tag, p.wd, p.m, p.rho, p.h, seg, nseg, mesh,
                                                    self.dtype(0.5 * self.opts.shield), self.clock, p.x, self.nproj],
                  device=self.device)

    def _walls(self):
        p, o = self.particles, self.opts
        seg, nseg, mesh, _ = self._wall_geo
        wp.launch(self.kw.update, dim=p.n,
                  inputs=[p.x, p.tag, self.nb.nbr, self.nb.count, self.period, self.dtype(self.scene.gamma - 1.0),
                          0 if self.walls.slip else 1, self.hlim, self.dtype(o.skin), self.dtype(self._ghost_hmax),
                          seg, nseg, mesh, self.clock,
                          p.v, p.e, p.m, p.rho, p.h, p.vol, p.wn, p.wd, self.npen], device=self.device)

    def _reorder(self):
        p = self.particles
        self.nb.sort(p.x, p.h, p.n)
        p.permute(self.nb.idx, extra=self._carried())
        self.nb.mark_sorted(p.n)

    def _carried(self):
        """Work arrays that travel with the particles when they are reordered or compacted."""
        return [(self, "s_prev")] + ([(self, "acc"), (self, "dedt")] if self.kdk else [])

    def _step(self):
        p, k, dev = self.particles, self.ki, self.device
        sh = [self._shield, p.wn, p.wd, p.m, p.rho]
        dual = self.dtype(self.opts.dual_energy)
        if self.kdk:
            if self._stale:
                # particles were created, removed or restored without their rates: evaluate afresh
                # (host-side flag, set only between chunks; never inside a captured chunk)
                self._evaluate(want_dt=True, switch=False)
                self._stale = False
            wp.launch(k.choose_dt, dim=1, inputs=[self.dt_min, self.clock, self.fail, self.step_dev, 1], device=dev)
            wp.launch(k.kdk_drift, dim=p.n, inputs=[self.clock, self.lo, self.period, p.tag, self.acc, self.dedt,
                                                    self._total, dual] + sh + [self.v0, self.e0, self.e1, p.x, p.v, p.e],
                      device=dev)
            self._project()
            self._evaluate(want_dt=2, switch=True)
            wp.launch(k.kdk_kick, dim=p.n, inputs=[self.clock, p.tag, self.acc, self.dedt, self._total, dual,
                                                   self.v0, self.e0, self.e1, p.v, p.e], device=dev)
        else:
            wp.launch(k.choose_dt, dim=1, inputs=[self.dt_min, self.clock, self.fail, self.step_dev, 0], device=dev)
            wp.launch(k.save, dim=p.n, inputs=[p.x, p.v, p.e, self._total, self.x0, self.v0, self.e0], device=dev)
            self._evaluate(want_dt=False, switch=True)
            wp.launch(k.stage1, dim=p.n, inputs=[self.clock, self.lo, self.period, p.tag, self.acc, self.dedt,
                                                 self._total, dual] + sh + [p.x, p.v, p.e],
                      device=dev)
            self._project()
            self._evaluate(want_dt=True, switch=False)
            wp.launch(k.stage2, dim=p.n, inputs=[self.clock, self.lo, self.period, p.tag, self.acc, self.dedt,
                                                 self._total, dual] + sh +
                      [self.x0, self.v0, self.e0, p.x, p.v, p.e],
                      device=dev)
            self._project()
        if self.adapt and self.opts.shift:
            # positions only (after the step, from the last evaluation's lists): not conservative of
            # anything but the particle order, so it is kept off near shocks
            wp.launch(self.ka.shift_velocity, dim=p.n,
                      inputs=[p.x, p.v, p.m, p.rho, p.h, p.tag, p.shock, self.dtype(self.opts.shock_threshold),
                              self.nb.nbr, self.nb.count, self.period, self.vshift], device=dev)
            wp.launch(self.ka.shift_apply, dim=p.n, inputs=[self.clock, self.vshift, self.lo, self.period, p.x],
                      device=dev)
        if self.open is not None:
            wp.launch(self.kc.convert, dim=p.n, inputs=[p.x, self._x_in, self._out_lo, self._out_hi, p.tag],
                      device=dev)
        if self.driven is not None and self.driven.box is not None:
            wp.launch(self.kc.driven_convert, dim=p.n,
                      inputs=[p.x, self._box_lo, self._box_hi, p.m, p.rho, p.tag, p.vol], device=dev)
        wp.launch(k.advance_clock, dim=1, inputs=[self.clock, self.step_dev], device=dev)
        wp.launch(k.health, dim=p.n, inputs=[p.x, p.v, p.e, p.rho, p.tag, self.step_dev, self.fail], device=dev)

    # ------------------------------------------------------------------ running
    def advance_to(self, t_target, progress=None):
        """Advance until time t_target (exactly), in chunks of device-resident steps."""
        if not self._initialised:
            self.initialise()
        c = self.clock.numpy()
        c[T_TARGET] = t_target
        self.clock.assign(c)
        while self.time < t_target:
            if self.step_count - self.last_reorder >= self.opts.reorder_every:
                self._reorder()
                self.last_reorder = self.step_count
            if self.dt_last > 0:
                est = (t_target - self.time) / self.dt_last
                chunk = int(max(1, min(self._chunk_cap, math.floor(0.9 * est))))
                if self.adapt:
                    chunk = max(1, min(chunk, self.opts.adapt_every - (self.step_count - self.last_adapt)))
                if self.open is not None and self.open.inlet is not None:
                    # the inlet buffer must not run dry before the next open pass
                    inl = self.open.inlet
                    travel = inl.buffer - 2.0 * SUPPORT * self._inlet_hmax * self.opts.skin - 2.0 * inl.spacing
                    chunk = max(1, min(chunk, int(travel / (inl.v[0] * self.dt_last * 1.5))))
                if self.driven is not None and self.driven.refill is not None and self.driven.speed > 0:
                    chunk = max(1, min(chunk, int(self.driven.travel / (self.driven.speed * self.dt_last))))
            else:
                chunk = 1
            if self.opts.integrator == "auto":
                self._safe_point()
            self._checkpoint()
            while True:
                for _ in range(chunk):
                    self._step()
                try:
                    synced = self._sync(progress)
                except SimulationFailure as exc:
                    # the leapfrog's closing kick is not positivity preserving (TVD-RK2 is wherever
                    # forward Euler is): redo with TVD-RK2 from a kept state before the failure (the
                    # states just before it are spoiled already), first fallback_steps / 4 back and, if
                    # TVD-RK2 fails again, fallback_steps back
                    if not self._fall_back(self.step_count, str(exc)):
                        raise
                    break
                if synced:
                    self.stats["particle_steps"] = self.stats.get("particle_steps", 0) + chunk * self.particles.n
                    # about one host round trip per second of work: the cap doubles up to CHUNK_WORK / N
                    if chunk >= self._chunk_cap:
                        self._chunk_cap = max(self._chunk_cap, min(self._chunk_limit(), 2 * self._chunk_cap))
                    if self.open is not None:
                        self._open_pass()
                    if self.driven is not None and self.driven.refill is not None:
                        self._refill_driven()
                    if self.adapt and self.step_count - self.last_adapt >= self.opts.adapt_every:
                        self.adapt_pass()
                    break
                # a neighbour list overflowed inside the chunk: lists were grown; redo the chunk
                self._rollback()

    def _chunk_limit(self):
        work = CHUNK_WORK["cuda" if self.device.is_cuda else "cpu"]
        return int(max(8, min(MAX_CHUNK, work / max(1, self.particles.n))))

    def use_rk2(self):
        """Advance with TVD-RK2 from now on (integrator "auto" after a failure; a restart of such a run)."""
        if not self.kdk:
            return
        self.kdk = False
        self._alloc_stage_copies(self.v0.shape[0])  # the size of the other work arrays
        self._ckpt_cap = -1  # the checkpoint no longer carries the leapfrog's rates: size it afresh

    def _safe_point(self):
        """integrator "auto": keep host copies of the states at chunk starts, at least fallback_steps / 4
        steps apart, reaching fallback_steps back."""
        if not self.kdk:
            # a TVD-RK2 redo well past the failure it redid: the kept states are not needed any more
            if self._safe and self._redo is not None and self.step_count > self._redo[1] + self.opts.fallback_steps:
                self._safe = []
            return
        gap = max(1, self.opts.fallback_steps // 4)
        if self._safe and self.step_count - self._safe[-1]["step"] < gap:
            return
        snap = {"data": self.state_numpy(), "clock": self.clock_state(), "stats": dict(self.stats),
                "last_adapt": getattr(self, "last_adapt", 0), "step": self.step_count}
        self._safe = (self._safe + [snap])[-6:]

    def _fall_back(self, fail_step, reason):
        """integrator "auto": after a failed chunk, go on with TVD-RK2 from a kept state. The first
        failure (of the leapfrog) goes back to the newest state at least fallback_steps / 4 before it;
        a failure of that redo before it has passed the first failure by as much, to the newest state
        at least fallback_steps before the first failure. Returns False where there is nothing left to
        try (the caller raises the failure)."""
        if self.opts.integrator != "auto" or not self._safe:
            return False
        if self.kdk:
            level, first = 1, fail_step
            back = max(1, self.opts.fallback_steps // 4)
        elif self._redo is not None and self._redo[0] == 1 and fail_step <= self._redo[1] + self.opts.fallback_steps:
            level, first = 2, self._redo[1]
            back = self.opts.fallback_steps
        else:
            return False
        self._rollback()
        old = [sp for sp in self._safe if first - sp["step"] >= back]
        sp = old[-1] if old else self._safe[0]
        if level == 2 and sp["step"] >= self._redo[2]:
            return False  # no state older than the one the first redo started from
        self.use_rk2()
        self.restore(sp["data"], sp["clock"])
        self.stats = dict(sp["stats"])
        if self.adapt:
            self.last_adapt = sp["last_adapt"]
        self._redo = (level, first, sp["step"])
        self.fallback = (self.step_count, self.time, reason)
        why = reason.split(";")[0].split(": ", 1)[-1]
        self.fallback_log.append((int(fail_step), int(self.step_count), why))
        what = "the leapfrog" if level == 1 else "the TVD-RK2 redo"
        print(f"warpsph: {what} failed at step {fail_step} ({why}); "
              f"redoing from step {self.step_count}, t = {self.time:.6g}, with TVD-RK2", file=sys.stderr, flush=True)
        return True

    def _grow(self, capacity):
        """Larger particle arrays (inflow): fields, neighbour lists and work arrays."""
        p = self.particles
        old_sprev = self.s_prev
        p.grow(capacity)
        self.nb.ensure(p.capacity)
        self._alloc_work(p.capacity)  # fresh work arrays: a leapfrog run re-evaluates its rates
        wp.copy(self.s_prev, old_sprev, count=old_sprev.shape[0])

    def _open_pass(self):
        """Remove frozen outflow far past the outlets (compaction) and refill the inlet buffer."""
        p, ko, dev = self.particles, self.kc, self.device
        self._stale = True
        o = self.open
        if (o.outlet_lo or o.outlet_hi) and p.n > 0:
            n = p.n
            keep = wp.empty(n, dtype=wp.int32, device=dev)
            wp.launch(ko.keep_flags, dim=n, inputs=[p.x, p.tag, self._rm_lo, self._rm_hi, keep], device=dev)
            self.stats["outflow"] += n - self._compact(keep)
        inl = o.inlet
        if inl is None:
            return
        self._tail.fill_(self.dtype(1e30))
        wp.launch(ko.inlet_tail, dim=p.n, inputs=[p.x, p.tag, self._tail], device=dev)
        tail = float(self._tail.numpy()[0])
        if tail >= 1e29:
            tail = inl.x  # the buffer ran empty (cannot happen with the chunk limit): refill from the plane
        else:
            tail -= self._inlet_off  # the last layer's base (its template's most upstream offset lies below it)
        layers = int(math.floor((tail - (inl.x - inl.buffer)) / inl.spacing + 1e-9))
        if layers <= 0:
            return
        per = len(inl.template)
        new = layers * per
        if p.n + new > p.capacity:
            self._grow(int((p.n + new) * GROW) + 64)
        wp.launch(ko.emit, dim=new,
                  inputs=[p.n, per, self.dtype(tail - inl.spacing), self.dtype(inl.spacing), self._template,
                          self.vec(*inl.v), self.dtype(inl.e), self.dtype(inl.rho), self._template_vol,
                          self._template_h, self.dtype(self.opts.alpha_min if self.opts.switch else self.opts.alpha_max),
                          wp.int64(self.next_id), p.x, p.v, p.e, p.rho, p.m, p.h, p.alpha, p.tag, p.id, p.div_v],
                  device=dev)
        self.next_id += new
        self.stats["inflow"] += new
        p.n += new
        p.n_dev.assign(np.array([p.n], dtype=np.int32))

    def _refill_driven(self):
        """Remove every driven particle and lay the driven layers down afresh at the current time."""
        p, dev = self.particles, self.device
        self._stale = True
        keep = wp.empty(p.n, dtype=wp.int32, device=dev)
        wp.launch(self.kc.keep_untagged, dim=p.n, inputs=[p.tag, TAG_DRIVEN, keep], device=dev)
        self._compact(keep)
        new = dict(self.driven.refill(self.time))
        k = len(np.asarray(new["m"]))
        new.setdefault("tag", np.full(k, TAG_DRIVEN, dtype=np.int32))
        new.setdefault("alpha", self.opts.alpha_min if self.opts.switch else self.opts.alpha_max)
        new.setdefault("wd", FAR)
        new["id"] = self.next_id + np.arange(k, dtype=np.int64)
        self.next_id += k
        if p.n + k > p.capacity:
            self._grow(int((p.n + k) * GROW) + 64)
        p.append_numpy(**new)
        self.stats["refills"] += 1

    def _flag_scan(self, flag):
        """Exclusive prefix sum of an int32 flag per live particle, and the flags' total (one host read)."""
        n = self.particles.n
        scan = wp.empty(n, dtype=wp.int32, device=self.device)
        wp.utils.array_scan(flag, scan, inclusive=False)
        wp.launch(self.kc.count_kept, dim=1, inputs=[flag, scan, n, self._cnt], device=self.device)
        return scan, int(self._cnt.numpy()[0])

    def _compact(self, keep):
        """Keep the particles whose flag is set, in order (prefix sum + gather). Returns the count."""
        p, dev = self.particles, self.device
        scan, kept = self._flag_scan(keep)
        if kept < p.n:
            idx = wp.empty(kept, dtype=wp.int32, device=dev)
            wp.launch(self.kc.compact_index, dim=p.n, inputs=[keep, scan, idx], device=dev)
            p.n = kept
            p.n_dev.assign(np.array([kept], dtype=np.int32))
            p.permute(idx, extra=self._carried())
        return kept

    def adapt_pass(self):
        """Reference spacing, merge and split (device kernels; the host reads two counts)."""
        p, ka, o, dev = self.particles, self.ka, self.opts, self.device
        self.last_adapt = self.step_count
        self._stale = True
        n = p.n
        nb = self.nb
        # fresh lists at the current positions (an open pass may have compacted the arrays)
        nb.ensure(p.capacity)
        nb.update(p.x, p.h, n)
        if o.adapt_shock:
            self._dmin.zero_()
            wp.launch(ka.min_div, dim=n, inputs=[p.div_v, p.tag, self._dmin], device=dev)
            wp.launch(ka.indicator, dim=n, inputs=[p.div_v, p.tag, self._dmin, p.h, p.cs, self.dtype(1.0e-3),
                                                   nb.nbr, nb.count, p.shock], device=dev)
        seg, nseg, mesh, _ = self._refine_geo
        wp.launch(ka.target, dim=n, inputs=[p.x, p.tag, p.shock, self.dtype(self.ds_min), self.dtype(self.ds_max),
                                            self.dtype(o.shock_threshold), 1 if o.adapt_shock else 0,
                                            self.dtype(self._refine_dist),
                                            seg, nseg, mesh, self._boxes, self._nbox, p.ds], device=dev)
        tmp = wp.empty_like(p.ds)
        src, dst = p.ds, tmp
        for _ in range(self._grade_passes):
            wp.launch(ka.grade, dim=n, inputs=[p.x, p.tag, nb.nbr, nb.count, self.period, self.dtype(o.c_r), src, dst],
                      device=dev)
            src, dst = dst, src
        p.ds = src
        merged = 0
        if o.adapt_merge:
            partner = wp.empty(n, dtype=wp.int32, device=dev)
            keep = wp.empty(n, dtype=wp.int32, device=dev)
            wp.launch(ka.merge_partner, dim=n, inputs=[p.x, p.tag, p.m, p.rho, p.ds, nb.nbr, nb.count, self.period,
                                                       1 if p.walls else 0, p.wd, p.wn,
                                                       self.dtype(merge_factor(o.merge_factor)), partner], device=dev)
            wp.launch(ka.merge_apply, dim=n, inputs=[partner, self.period, self.lo, self.s_prev, p.x, p.v, p.m,
                                                     p.rho, p.h, p.e, p.alpha, p.id, keep], device=dev)
            kept = self._compact(keep)
            merged = n - kept
            self.stats["merges"] += merged
        if o.adapt_split:
            n = p.n
            flag = wp.empty(n, dtype=wp.int32, device=dev)
            if o.split_crowd > 0 and merged:
                nb.update(p.x, p.h, n)  # merges moved and compacted particles: the lists must follow
            self._ncrowd.zero_()
            wp.launch(ka.split_flags, dim=n, inputs=[p.tag, p.m, p.rho, p.ds, 1 if p.walls else 0, p.wd, p.x, p.h,
                                                     self.dtype(o.eta), self.dtype(o.split_crowd),
                                                     self.dtype(split_factor(self.dim, o.split_factor, o.merge_factor)),
                                                     nb.nbr, nb.count, self.period, self.dtype(self._m_floor), flag,
                                                     self._ncrowd],
                      device=dev)
            scan, ns = self._flag_scan(flag)
            if ns:
                new = ns * (ka.nd - 1)
                if n + new > p.capacity:
                    self._grow(int((n + new) * GROW) + 64)
                wp.launch(ka.split_apply, dim=n,
                          inputs=[flag, scan, n, wp.int64(self.next_id), self.dtype(o.eta), self.period, self.lo, self.s_prev, p.x, p.v,
                                  p.m, p.rho, p.h, p.e, p.p, p.cs, p.div_v, p.shock, p.ds, p.alpha, p.tag, p.id],
                          device=dev)
                self.next_id += new
                p.n = n + new
                p.n_dev.assign(np.array([p.n], dtype=np.int32))
                self.stats["splits"] += ns
            if o.split_crowd > 0:
                self.stats["splits_deferred"] = self.stats.get("splits_deferred", 0) + int(self._ncrowd.numpy()[0])

    def _checkpoint(self):
        """Copy the step state on the device (cheap next to a chunk of steps), for _rollback."""
        p = self.particles
        names = [(p, n) for n in p.state_fields] + self._carried() + [
            (self, "clock"), (self, "step_dev"), (self, "dt_min"), (self, "fail"), (self, "nsing"), (self, "npen"),
            (self, "nproj")]
        if not hasattr(self, "_ckpt") or self._ckpt_cap != p.capacity:
            self._ckpt = [wp.empty_like(getattr(o, n)) for o, n in names]
            self._ckpt_cap = p.capacity
        self._ckpt_names = names
        for i, (o, n) in enumerate(names):
            wp.copy(self._ckpt[i], getattr(o, n))
        self._ckpt_host = (self.time, self.step_count, self.dt_last, dict(self.stats), self._stale)
        self.nb.maxcount.zero_()

    def _rollback(self):
        for i, (o, n) in enumerate(self._ckpt_names):
            wp.copy(getattr(o, n), self._ckpt[i])
        self.time, self.step_count, self.dt_last, stats, self._stale = self._ckpt_host
        self.stats = dict(stats)
        self.nb.maxcount.zero_()
        self.nfail.zero_()
        self.ncap.zero_()
        self.rollbacks += 1

    def _sync(self, progress):
        """Read the clock and health flags (one host round trip per chunk). Returns False when a
        neighbour list overflowed during the chunk (its lists are grown; the caller rolls back)."""
        if self._check_lists():
            return False
        c = self.clock.numpy()
        self.time = float(c[T])
        step = int(self.step_dev.numpy()[0])
        if step > self.step_count:
            self.dt_last = float(c[DT])
            # the last real step's dt, for the progress line (steps past an output time have dt = 0)
            self.dt_shown = float(c[DT_PREV]) if c[DT_PREV] > 0 else self.dt_last
        self.step_count = step
        fail = self.fail.numpy()
        ns = self.nsing.numpy()
        self.stats["nsing"] = int(ns[0])
        self.stats["nfit"] = int(ns[1])
        self.stats["h_capped"] = max(self.stats["h_capped"], int(self.ncap.numpy()[0]))
        if self.walls is not None:
            self.stats["penetrations"] = int(self.npen.numpy()[0])
            self.stats["wall_projections"] = int(self.nproj.numpy()[0])
        self.ncap.zero_()
        nf = int(self.nfail.numpy()[0])
        if nf:
            self.stats["h_unconverged"] += nf
            self.nfail.zero_()
        if fail[0]:
            raise self._failure(fail)
        if progress is not None:
            progress(self)
        return True

    def _failure(self, fail):
        step, idx, reason = int(fail[1]), int(fail[2]), int(fail[3])
        p = self.particles
        msg = [f"simulation failed at step {step}, t = {self.time:.6g}: {FAIL_TEXT.get(reason, 'unknown')}"]
        if self.fallback is not None:
            msg.append(f"TVD-RK2 had taken over from the leapfrog at step {self.fallback[0]}, t = {self.fallback[1]:.6g}")
        if reason == FAIL_DT:
            msg.append(f"time step fell below dt_floor = {self.opts.dt_floor:g}")
        if idx >= 0:
            d = p.to_numpy(("x", "v", "rho", "e", "p", "h", "id", "m"))
            msg.append(f"particle id {int(d['id'][idx])} at x = {d['x'][idx].tolist()}: rho = {float(d['rho'][idx])!r}, "
                       f"e = {float(d['e'][idx])!r}, p = {float(d['p'][idx])!r}, v = {d['v'][idx].tolist()}, "
                       f"h = {float(d['h'][idx])!r}")
            msg.append(self._failure_context(idx, d))
            bad = np.nonzero(~((d["rho"] > 0) & (d["e"] > 0) & np.isfinite(d["e"]) &
                               np.all(np.isfinite(d["x"]), axis=1) & np.all(np.isfinite(d["v"]), axis=1)))[0]
            if bad.size:
                msg.append(f"{bad.size} particle(s) bad; ids {[int(i) for i in d['id'][bad[:10]]]}")
        return SimulationFailure("; ".join(msg))

    def _failure_context(self, idx, d):
        """Where the failing particle sits (the nearest body, in its own spacings) and which rate of the last
        evaluation drove it: the acceleration (dt |a| against the sound speed) or the energy equation (dt |de/dt|
        against e), with its neighbour count."""
        out = []
        x = d["x"][idx]
        spacing = float(d["m"][idx] / d["rho"][idx]) ** (1.0 / self.dim) if d["rho"][idx] > 0 else float(d["h"][idx])
        if self.walls is not None:
            name, dist = self.walls.nearest(x)
            side = "inside" if dist < 0 else "from"
            out.append(f"{abs(dist):.3g} ({abs(dist) / spacing:.2g} spacings) {side} body {name!r}")
        a = self.acc.numpy()[idx].reshape(-1)
        v = d["v"][idx].reshape(-1)
        dedt = float(self.dedt.numpy()[idx]) - (float(np.dot(v, a)) if self._total else 0.0)
        dt = self.dt_last
        cs = math.sqrt(max(self.scene.gamma * (self.scene.gamma - 1.0) * abs(float(d["e"][idx])), 0.0))
        ra = dt * float(np.linalg.norm(a)) / max(cs, 1e-300)
        re = dt * abs(dedt) / max(abs(float(d["e"][idx])), 1e-300)
        term = "the energy equation" if re >= ra else "the acceleration"
        out.append(f"driven by {term}: |dv/dt| = {float(np.linalg.norm(a)):.4g} (dt |a| / c = {ra:.3g}), "
                   f"de/dt = {dedt:.4g} (dt |de/dt| / |e| = {re:.3g}), {int(self.nb.count.numpy()[idx])} neighbours")
        return "; ".join(out)

    # ------------------------------------------------------------------ state
    def state_numpy(self):
        p = self.particles
        d = p.to_numpy()
        d["entropy_prev"] = self.s_prev.numpy()[: p.n].copy()
        if self.kdk and not self._stale:
            # the leapfrog's pending rates (its next opening kick), for a bit-for-bit restart
            d["acc"] = self.acc.numpy()[: p.n].copy()
            d["dedt"] = self.dedt.numpy()[: p.n].copy()
        return d

    def restore(self, data, clock):
        """Restore a state written by warpsph.io (restart) or kept by _safe_point; `clock` has the keys
        of clock_state (a snapshot's attributes do). Nothing is re-evaluated: the snapshot holds every
        quantity the next step reads (h, rho, alpha, the switch memory, the pending dt), so a restarted
        run continues bit for bit."""
        time, step, dt_last = float(clock["time"]), int(clock["step"]), float(clock["dt"])
        dt_prev, last_reorder, dt_next = float(clock["dt_prev"]), int(clock["last_reorder"]), float(clock["dt_next"])
        p = self.particles
        n = len(data["m"])
        if n > p.capacity:
            p.grow(int(n * 1.25) + 32)
        fields = {k: data[k] for k in ("x", "v", "m", "rho", "h", "e", "p", "cs", "alpha", "id", "tag",
                                         "div_v", "ds", "shock", "wn", "wd", "vol") if k in data}
        p.set_numpy(n, **fields)
        if hasattr(self, "next_id"):
            self.next_id = int(np.max(np.asarray(data["id"]))) + 1
        cap = p.capacity
        self.nb.ensure(cap)
        if self.C.shape[0] < cap:
            self._alloc_work(cap)
        if "entropy_prev" in data:
            sp = self.s_prev.numpy()
            sp[:n] = data["entropy_prev"]
            self.s_prev.assign(sp)
        self._stale = True
        if self.kdk and "acc" in data and "dedt" in data:
            for name in ("acc", "dedt"):
                arr = getattr(self, name).numpy()
                arr[:n] = np.asarray(data[name]).reshape(arr[:n].shape)
                getattr(self, name).assign(arr)
            self._stale = False
        c = self.clock.numpy()
        c[T] = time
        c[DT_PREV] = dt_prev
        self.clock.assign(c)
        self.step_dev.assign(np.array([step], dtype=np.int64))
        self.time, self.step_count, self.dt_last, self.last_reorder = time, step, dt_last, last_reorder
        # the schedule of the passes between chunks, and the next new particle's id (outflow may have
        # removed the largest ids): a restart continues bit for bit
        if "chunk_cap" in clock:
            self._chunk_cap = int(clock["chunk_cap"])
        if self.adapt and "last_adapt" in clock:
            self.last_adapt = int(clock["last_adapt"])
        if hasattr(self, "next_id") and int(clock.get("next_id", -1)) >= self.next_id:
            self.next_id = int(clock["next_id"])
        self.dt_min.assign(np.array([dt_next]))
        self.nb.update(p.x, p.h, p.n)
        self._check_lists()
        self._initialised = True

    def clock_state(self):
        c = self.clock.numpy()
        return {"time": float(c[T]), "step": self.step_count, "dt": self.dt_last, "dt_prev": float(c[DT_PREV]),
                "last_reorder": self.last_reorder, "dt_next": float(self.dt_min.numpy()[0]),
                "chunk_cap": self._chunk_cap, "last_adapt": int(getattr(self, "last_adapt", 0)),
                "next_id": int(getattr(self, "next_id", -1))}

    def derivatives_numpy(self):
        """MI1 correction matrices and the fitted Hessians of v and e as full matrices (host copies):
        C (N, d, d), ddv (N, d, d, d), dde (N, d, d); ddv/dde are zero without the quadratic fit."""
        n, d = self.particles.n, self.dim
        out = {"C": unpack_sym_numpy(self.C.numpy()[:n], d)}
        if self.opts.reconstruction > 1:
            out["ddv"] = unpack_sym_numpy(self.ddv.numpy()[:n], d)
            out["dde"] = unpack_sym_numpy(self.dde.numpy()[:n], d)
        else:
            out["ddv"] = np.zeros((n, d, d, d))
            out["dde"] = np.zeros((n, d, d))
        return out

    def totals(self):
        """Mass, momentum and total energy of the fluid particles (float64 sums on the host)."""
        d = self.particles.to_numpy(("m", "v", "e", "tag"))
        f = d["tag"] == 0
        m = d["m"][f].astype(np.float64)
        v = d["v"][f].astype(np.float64)
        e = d["e"][f].astype(np.float64)
        return {"mass": m.sum(), "momentum": (m[:, None] * v).sum(axis=0),
                "energy": float((m * (e + 0.5 * (v * v).sum(axis=1))).sum())}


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
        eta_text = f"ETA {eta:.1f} s" if math.isfinite(eta) else "ETA -"
        stream.write(f"t = {t:.5g} / {tend:g}  step {solver.step_count}  dt {getattr(solver, 'dt_shown', solver.dt_last):.3e}  "
                     f"N {solver.particles.n}{extra}  wall {wall:.1f} s  {eta_text}\n")
        stream.flush()

    return cb
