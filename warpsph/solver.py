"""Solver: the run's arrays and the stage lists its scene needs, built once; a thin front for the parts.

- warpsph.state: the particles, the integrator's carried arrays and the clock (what a restart needs), and the
  evaluation's work arrays;
- warpsph.stages: one function per stage of an evaluation, and the stage lists;
- warpsph.integrators: the kick-drift-kick leapfrog, TVD-RK2 and the `auto` fallback;
- warpsph.driver: chunks of device-resident steps, checkpoint and rollback, the failure report, progress;
- warpsph.features: walls, open boundaries, driven boundaries and adaptivity, each with its set-up, its stages,
  its chunk limit and its pass between chunks.
`describe()` (what `warpsph run --dry-run` prints) lists the stages from the same lists the steps run.
"""
import math
import sys

import numpy as np
import warp as wp

from warpsph import driver, integrators, stages, state
from warpsph.errors import WarpsphError
from warpsph.features import GROW
from warpsph.kernels.common import SUPPORT, mat_t, vec_t
from warpsph.kernels.density import density_kernels
from warpsph.kernels.forces import force_kernels
from warpsph.kernels.forces_half import half_force_kernels
from warpsph.kernels.gradients import gradient_kernels
from warpsph.kernels.integrate import STATUS_SIZE, integrate_kernels
from warpsph.kernels.layout import DT_FLOOR, DT_MAX, T, T_TARGET
from warpsph.kernels.open import open_kernels
from warpsph.kernels.records import record_kernels
from warpsph.neighbors import NeighborSearch
from warpsph.particles import Particles

progress_printer = driver.progress_printer
FORCE_TEXT = {"half": "each pair once, added to both sides", "gather": "a thread a particle, gathering its pairs",
              "packed": "a thread a particle, gathering packed neighbour records"}
LIST_FIT = 1.25  # neighbour lists hold this factor over the largest count seen (overflow: rollback, regrow)


def initial_capacity(scene, n):
    """The particle arrays' starting size for n particles. The count is fixed unless particles are created
    (splits, inflow); then the headroom is GROW, and more is added when needed, so it is kept small: device
    memory per particle includes it (issue 7: <= 1 kB in 3D)."""
    return int(n * (GROW if (scene.open is not None or scene.options.adapt) else 1.02)) + 32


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
    except Exception:  # Warp raises RuntimeError/ValueError for unknown devices
        names = [str(d) for d in wp.get_devices()]
        raise WarpsphError(f"unknown or unavailable device {device!r}; available: {', '.join(names)}") from None


class Solver:
    def __init__(self, scene, device=None, precision=None, comm=None, decomposition=None):
        from warpsph.features.adaptivity import AdaptFeature
        from warpsph.features.driven import DrivenFeature
        from warpsph.features.open import OpenFeature
        from warpsph.features.walls import WallFeature

        if comm is None:
            scene.validate()
        else:
            scene.options.validate()  # a rank's part of a scene the caller validated whole
        self.scene = scene
        self.opts = opts = scene.options
        if precision is not None:
            opts.precision = precision
            opts.validate()
        self.device = resolve_device(device)
        self.dim = dim = scene.dim
        self.kdk = opts.integrator in ("kdk", "auto")
        self.fallback = None  # "auto": (step, time, reason) where the leapfrog failed and TVD-RK2 took over
        self._safe = []       # "auto": host copies of earlier states to redo a failure from (integrators.safe_point)
        self._kept = state.KeptStates()  # their buffers
        self._redo = None     # "auto": (level, first failed step, step redone from) after a fall-back
        self.fallback_log = []  # "auto": one (failed step, step redone from, reason) per fall-back, for the summary
        self.features = {}    # name -> feature object (warpsph.features), for the scene's features only
        # several ranks (warpsph.mpi): this rank's particles are the first particles.n, its halo the next n_halo
        self.comm, self.decomposition, self.n_halo, self.imbalance = comm, decomposition, 0, 1.0
        if comm is not None:
            from warpsph.domains import Halo
            self.halo = Halo(comm, scene.dim, scene.domain, scene.periodic)
        P = scene.particles
        fields, n = state.initial_fields(scene, opts)
        cap = initial_capacity(scene, n)
        self.walls, self.open, self.driven = scene.walls, scene.open, scene.driven
        if self.walls is not None:
            self.features["walls"] = WallFeature(self.walls, P, n, fields, comm)
        self.particles = Particles.from_numpy(dim, opts.precision, self.device, capacity=cap,
                                              walls=self.walls is not None, **fields)
        self.dtype = self.particles.dtype
        self.vec = vec_t(dim, self.dtype)
        self.mat = mat_t(dim, self.dtype)
        self.period = self.vec(*scene.period)
        self.lo = self.vec(*[lo for lo, _ in scene.domain])
        extent = [hi - lo for lo, hi in scene.domain]
        h0 = float(np.median(np.asarray(fields["h"], dtype=np.float64)))
        # list reuse on one process (several ranks plan their halo with every list: rebuilt every evaluation)
        self.reuse_lists = bool(opts.list_reuse) and self.comm is None
        if opts.list_reuse and self.comm is not None and self.comm.rank == 0:
            print(f"warpsph: note: list_reuse is for one process; on {self.comm.size} ranks the neighbour lists are "
                  f"rebuilt every evaluation", file=sys.stderr, flush=True)
        self.nb = NeighborSearch(dim, self.dtype, cap, scene.period, [lo for lo, _ in scene.domain], extent,
                                 h0, skin=opts.skin, kmax=opts.kmax or None, device=self.device,
                                 reuse=self.reuse_lists)
        fm = bool(opts.fast_math) and self.dtype == wp.float32 and self.device.is_cuda
        self.kd = density_kernels(dim, self.dtype, opts.kernel, fm)
        # the force pass: by default the CPU takes each pair once (kernels/forces_half.py), CUDA gathers (kf.mi1);
        # "packed" gathers from packed neighbour records (kernels/records.py)
        fp = opts.force_pass
        self.force_pass = fp if fp != "auto" else ("gather" if self.device.is_cuda else "half")
        if self.force_pass == "half" and self.device.is_cuda:
            raise WarpsphError("solver option force_pass='half' is the CPU's pass (it adds each pair to both sides, "
                               "which CUDA's threads would race on): use 'gather' or 'packed' on CUDA")
        packed = self.force_pass == "packed"
        self.krec = record_kernels(dim, self.dtype, opts.reconstruction)  # the packed passes' neighbour records
        self.kg = gradient_kernels(dim, self.dtype, opts.kernel, opts.reconstruction, fm, packed)
        self.kf = force_kernels(dim, self.dtype, opts.kernel, opts.reconstruction, fm, packed)
        self.kh = (half_force_kernels(dim, self.dtype, opts.kernel, opts.reconstruction)
                   if self.force_pass == "half" else None)
        self.ki = integrate_kernels(dim, self.dtype)
        if self.walls is not None:
            self.features["walls"].attach(self)
        self._shield = self.dtype(opts.shield if self.walls is not None else 0.0)
        self.npen = wp.zeros(1, dtype=wp.int32, device=self.device)
        self.nproj = wp.zeros(1, dtype=wp.int32, device=self.device)
        self.stats = {"nsing": 0, "h_unconverged": 0, "h_capped": 0, "penetrations": 0}
        self.adapt = bool(opts.adapt)
        if self.adapt:
            self.features["adaptivity"] = AdaptFeature(self, P, n)
        if self.open is not None:
            self.features["open"] = OpenFeature(self)
        if self.driven is not None:
            self.features["driven"] = DrivenFeature(self)
        self.next_id = None
        if self.adapt or self.open is not None or (self.driven is not None and self.driven.refill is not None):
            # particles are created and removed: prefix-sum compaction and fresh ids
            self.kc = open_kernels(dim, self.dtype)
            self._cnt = wp.zeros(1, dtype=wp.int32, device=self.device)
            self.next_id = int(np.max(self.particles.id.numpy()[:n])) + 1
            if comm is not None:
                self.next_id = int(comm.max(self.next_id))  # the next id of all ranks' particles
        state.alloc_work(self, cap)
        self.clock = wp.zeros(7, dtype=wp.float64, device=self.device)
        # the clock and the counters, gathered for the one host copy at a chunk's end (warpsph.driver.sync)
        self.status_block = wp.zeros(7 + STATUS_SIZE, dtype=wp.float64, device=self.device)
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
        self.n_global = int(comm.sum(n)) if comm is not None else n
        self.step_count = 0
        self.last_reorder = -10 ** 9
        self.dt_last = 0.0
        self.rollbacks = 0
        self._chunk_cap = 8
        self._ckpt, self._ckpt_cap, self._ckpt_spent = None, -1, False
        self._initialised = False
        self._total = 1 if opts.energy == "total" else 0
        self._lists_current = False  # the driver's word to the first pass between chunks (warpsph.driver)
        # the stage lists, built once from the scene's features: the steps run them and describe() prints them
        self.evaluation = stages.evaluation_stages(self)
        self.after_step = stages.after_step_stages(self)
        self.projection = self.features["walls"].projection() if self.walls is not None else None

    # ------------------------------------------------------------------ the parts, by name
    advance_to = driver.advance_to
    state_numpy = state.state_numpy
    restore = state.restore
    clock_state = state.clock_state
    derivatives_numpy = state.derivatives_numpy
    totals = state.totals
    use_rk2 = integrators.use_rk2
    step = integrators.step  # one step of the current integrator (device launches only)
    sync = driver.sync       # the host's read of the clock and health flags after a chunk

    @property
    def particle_count(self):
        """The run's particles: all ranks' on several (n_global), this process's otherwise."""
        return self.n_global if self.comm is not None else self.particles.n

    @property
    def last_adapt(self):
        f = self.features.get("adaptivity")
        return f.last if f is not None else 0

    @property
    def adaptivity(self):
        """The adaptivity feature (ds_min, ds_max, the pass), or None."""
        return self.features.get("adaptivity")

    def adapt_pass(self):
        """One adaptivity pass now: reference spacing, merge and split."""
        self.features["adaptivity"].run(self)

    def carried(self):
        """Work arrays that travel with the particles when they are reordered or compacted."""
        return [(self, "s_prev")] + ([(self, "acc"), (self, "dedt")] if self.kdk else [])

    def stage_names(self):
        steps = integrators.step_names(self)
        for name in stages.PASS_ORDER:
            if name in self.features:
                steps += self.features[name].chunk_notes()
        return steps

    def describe(self, particles=None, device=None):
        """The run in a few lines; `particles` and `device` stand in for this solver's own where it was built on
        a subset of the scene (warpsph.estimate)."""
        s = self.scene
        lines = [f"scene      {s.name}", f"dim        {s.dim}", f"particles  {particles or self.particles.n}",
                 f"device     {device or self.device}", f"precision  {self.opts.precision}",
                 f"kernel     {self.opts.kernel} (eta = {self.opts.eta})",
                 f"gamma      {s.gamma}", f"t_end      {s.t_end}",
                 f"integrator {integrators.integrator_text(self)}",
                 f"forces     {self.force_pass} ({FORCE_TEXT[self.force_pass]})",
                 f"outputs    {len(s.output_times())} ({', '.join(f'{t:g}' for t in s.output_times()[:6])}"
                 f"{', ...' if len(s.output_times()) > 6 else ''})",
                 "stages     " + " -> ".join(self.stage_names())]
        return "\n".join(lines)

    def integrator_text(self):
        return integrators.integrator_text(self)

    # ------------------------------------------------------------------ set-up
    def initialise(self, max_outer=40):
        """Converge h and density on the initial particles, evaluate EOS, derivatives and dt."""
        comm = self.comm
        for _outer in range(max_outer):
            if comm is not None:
                stages.halo_state(self, None)
            self.update_lists()
            while self.check_lists():  # never work on truncated lists
                pass
            self.nfail.zero_()
            self._density()
            if comm is not None:
                stages.halo_density(self, None)
            nfail = int(self.nfail.numpy()[0])
            if (comm.sum(nfail) if comm is not None else nfail) == 0:
                break
        else:
            raise WarpsphError(f"smoothing length did not converge on the initial particles "
                               f"({int(self.nfail.numpy()[0])} particles left): check spacing and masses")
        self._fit_lists()
        if self.scene.pressure_from_initial_density and "p" in self.scene.particles:
            self._set_energy_from_pressure()
        stages.evaluate(self, want_dt=True, switch=False, rebuild=False, init_switch=True)
        self._stale = False
        self.nfail.zero_()
        self._initialised = True

    def _density(self):
        """The density stage with its h envelope (where the options ask for one)."""
        stages.density(self)
        if self.opts.h_envelope > 0:
            stages.h_envelope(self)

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
        rolled back and redone with larger lists (see warpsph.driver)."""
        if self.opts.kmax:
            return
        _, mc = self.nb.check()
        fit = int(mc * LIST_FIT) + 8
        if fit < self.nb.kmax:
            self.nb.ensure(self.particles.capacity, kmax=fit)
            self.update_lists()

    def check_lists(self, read=None):
        """Grow the neighbour lists where a count overflowed them; True when they were grown (the caller
        redoes what used the truncated lists). `read`: the grid's status and the largest count, read already
        (the driver's status block); else they are read here."""
        st, mc = self.nb.check() if read is None else read
        if st:
            raise WarpsphError(self.nb.status_message(st))
        if mc > self.nb.kmax:
            # grow the lists and rebuild; this is rare (set-up or strong compression). At most 2x per
            # retry: once a list has overflowed, later counts in that chunk come from a corrupted state
            self.nb.ensure(self.particles.capacity, kmax=int(min(mc, 2 * self.nb.kmax) * 1.2) + 8)
            self.update_lists()
            return True
        return False

    def update_lists(self, reuse=False):
        """Sort into cells and list the neighbours of this rank's particles (its halo among them). reuse (the
        evaluation's own update, with the list_reuse option): keep the lists where they still hold every pair."""
        p = self.particles
        self.nb.update(p.x, p.h, p.n, halo=self.n_halo, reuse=reuse)
