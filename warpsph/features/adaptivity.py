"""Adaptivity: volume-based split and merge with local and shock-based reference spacing, and shock-limited
shifting (kernels/spacing.py, kernels/adapt.py; the paper's sections II and II.A-B).

Set-up: ds_max and ds_min (from the options, or the initial spacing), the graded band's passes, the lightest
daughter a split may leave, and the geometry that local adaptivity refines next to. Stage after each step
(with `shift`): the shock-limited shifting of positions. Pass every `adapt_every` steps, the first of the passes
between chunks: shock indicator -> body distance -> reference spacing and grading -> merge -> split flags ->
compaction -> split, on the lists of the chunk's last evaluation (one process, the leapfrog; else lists built
afresh). The leapfrog's pending rates go with the particles, so the next step needs no fresh evaluation
(docs/decisions/rates-through-passes.md). Chunk limit: a chunk ends at the next pass.
"""
import math
from dataclasses import dataclass

import numpy as np
import warp as wp

from warpsph.domains import clear_halo
from warpsph.errors import WarpsphError
from warpsph.features import Feature, compact, flag_scan, make_room
from warpsph.kernels.adapt import adapt_kernels, merge_factor, split_factor
from warpsph.kernels.shift import shift_kernels
from warpsph.kernels.common import SUPPORT
from warpsph.launches import launch
from warpsph.stages import Stage, halo_state


@dataclass
class AdaptOptions:
    """The options of adaptivity (SolverOptions.adaptivity; also by their flat names, SolverOptions.ds_min)."""
    ds_min: float = 0.0            # finest reference spacing (0: half the initial spacing)
    ds_max: float = 0.0            # coarsest reference spacing (0: the initial spacing)
    c_r: float = 1.15              # growth of ds per neighbour ring away from refined zones
    shock_threshold: float = 0.6   # widened shock indicator above which ds = ds_min
    adapt_shock: bool = True       # solution adaptivity at shocks
    body_distance: float = 0.0     # local adaptivity: ds = ds_min within this distance of walls (0: off)
    refine_bodies: str = ""        # local adaptivity: only near these bodies (comma-separated names; "": every body)
    refine_boxes: tuple = ()       # local adaptivity: ds = ds_min inside these boxes, ((lo...), (hi...)) pairs (e.g.
    #                                a band refined from the inlet on, kept fine up to the body it feeds)
    adapt_measure: str = "volume"  # split/merge on V = m / rho ("volume", the paper's) or m / rho_ref ("mass",
    #                                rho_ref the initial fluid's median density: compressed gas refines in mass too)
    adapt_split: bool = True
    adapt_merge: bool = True
    split_factor: float = 0.0      # split above this V / V_ref (0: max(8/5, 1.1 * 2^d * 2/3), see kernels/adapt.py)
    merge_factor: float = 0.0      # merge below this V / V_ref (0: 2/3, Sun et al. 2021)
    split_crowd: float = 0.75      # no split while a neighbour is closer than this many cell sides (0: off)
    adapt_every: int = 5           # steps between adaptivity passes
    shift: bool = False            # shock-limited particle shifting (paper eq. 4-6), needs adapt

    def boxes(self, dim=None):
        """refine_boxes as a list of (lo, hi) tuples of floats; dim checks each box's size."""
        if isinstance(self.refine_boxes, str):
            raise WarpsphError(f"solver option refine_boxes={self.refine_boxes!r}: give (lo, hi) pairs of corners; "
                               f"text is read on the command line (-o refine_boxes=\"x0 y0 x1 y1; ...\")")
        out = []
        for box in self.refine_boxes:
            try:
                lo, hi = box
                lo, hi = tuple(float(v) for v in lo), tuple(float(v) for v in hi)
            except (TypeError, ValueError):
                raise WarpsphError(f"solver option refine_boxes: box {box!r} is not a (lo, hi) pair of corners "
                                   f"given as numbers") from None
            if len(lo) != len(hi) or not lo or (dim is not None and len(lo) != dim):
                raise WarpsphError(f"solver option refine_boxes: box {box!r} needs lo and hi corners of "
                                   f"{'one size' if dim is None else dim} coordinates")
            if not all(a < b for a, b in zip(lo, hi)):
                raise WarpsphError(f"solver option refine_boxes: box {box!r} has lo >= hi")
            out.append((lo, hi))
        return out

    def validate(self):
        if not self.c_r > 1:
            raise WarpsphError(f"solver option c_r={self.c_r!r} must exceed 1")
        if self.adapt_every < 1:
            raise WarpsphError(f"adapt_every={self.adapt_every!r} must be at least 1")
        if self.ds_min < 0 or self.ds_max < 0 or (self.ds_min and self.ds_max and self.ds_min > self.ds_max):
            raise WarpsphError(f"need 0 < ds_min ({self.ds_min}) <= ds_max ({self.ds_max})")
        if not (self.merge_factor == 0 or 0 < self.merge_factor < 1):
            raise WarpsphError(f"merge_factor={self.merge_factor!r} must lie in (0, 1) (0: the default 2/3)")
        mf = merge_factor(self.merge_factor)
        if self.split_factor and self.split_factor < 2 * mf:
            raise WarpsphError(f"split_factor={self.split_factor!r} must be at least twice merge_factor "
                               f"({mf:g}): a merged pair would split again")
        if self.body_distance < 0:
            raise WarpsphError(f"solver option body_distance={self.body_distance!r} must be >= 0")
        if self.refine_bodies and not self.body_distance:
            raise WarpsphError(f"solver option refine_bodies={self.refine_bodies!r} needs body_distance > 0")
        self.boxes()
        if self.adapt_measure not in ("volume", "mass"):
            raise WarpsphError(f"adapt_measure={self.adapt_measure!r} must be 'volume' or 'mass'")
        if not 0 < self.shock_threshold < 1:
            raise WarpsphError(f"shock_threshold={self.shock_threshold!r} must lie in (0, 1)")


class AdaptFeature(Feature):
    name = "adaptivity"

    def __init__(self, s, P, n):
        opts, dim = s.opts, s.dim
        self.ka = adapt_kernels(dim, s.dtype, opts.kernel)
        tag0 = np.asarray(P.get("tag", np.zeros(n, dtype=np.int32)))
        rho0 = np.asarray(P.get("rho", np.ones(n)), dtype=np.float64)
        m0 = np.asarray(P["m"], dtype=np.float64)
        if s.comm is not None:
            # on several ranks P is this rank's part: the reference spacing, density and lightest mass are the
            # whole scene's (the same on every rank and as on one process)
            parts = s.comm.allgather((tag0, rho0, m0))
            tag0, rho0, m0 = (np.concatenate([q[k] for q in parts]) for k in range(3))
        vol0 = m0[tag0 == 0] / rho0[tag0 == 0]
        spacing = float(np.median(vol0) ** (1.0 / dim))
        self.ds_max = opts.ds_max or spacing
        self.ds_min = opts.ds_min or 0.5 * self.ds_max
        # the lightest daughter a split may leave (kernels/adapt.py): a particle at the merge threshold of
        # ds_min in the thinnest gas at the start, or the lightest particle at the start if lighter
        fl = (tag0 == 0) | (tag0 == 4)
        self.m_floor = 0.999 * min(merge_factor(opts.merge_factor) * float(rho0[fl].min()) * self.ds_min ** dim,
                                   float(m0[fl].min())) if fl.any() else 0.0
        # the measure split and merge compare with V_ref = ds^d: the particle's volume m / rho (the paper's), or
        # with adapt_measure "mass" m / rho_ref, rho_ref the initial fluid's median density: a compressed layer is
        # then refined in mass, not only in volume, and an expanded one is not refined for its volume
        self.rho_ref = float(np.median(rho0[tag0 == 0])) if opts.adapt_measure == "mass" else 0.0
        if self.ds_min > self.ds_max:
            raise WarpsphError(f"ds_min = {self.ds_min} exceeds ds_max = {self.ds_max}")
        # the graded band is (ds_max - ds_min) / (c_r - 1) wide; a pass reaches at least the
        # kernel support of the finest particles, 2 eta ds_min
        band = (self.ds_max - self.ds_min) / (opts.c_r - 1.0)
        self.grade_passes = int(math.ceil(band / (SUPPORT * opts.eta * self.ds_min))) + 1
        self.dmin = wp.zeros(1, dtype=s.dtype, device=s.device)
        s.stats.update({"splits": 0, "merges": 0})
        self.ncrowd = wp.zeros(1, dtype=wp.int32, device=s.device)
        self.last = 0  # the step of the last pass
        self.work = {}  # the pass's work arrays (_work)
        self.flag = None
        s.particles.ds.fill_(s.dtype(self.ds_max))
        # the walls that local adaptivity refines next to (a placeholder when it is off)
        self.refine_geo, self.refine_dist = (wp.zeros(1, dtype=wp.vec4d, device=s.device), 0, wp.uint64(0), None), 0.0
        self.near = (s.vec(), s.vec())  # the refined walls' bounding box, widened by body_distance
        if opts.body_distance and s.walls is not None:
            self.refine_dist = float(opts.body_distance)
            walls = s.walls.subset(opts.refine_bodies) if opts.refine_bodies else s.walls
            self.refine_geo = walls.device_data(s.device) if opts.refine_bodies else s.features["walls"].geo
            lo, hi = walls.bounds()
            self.near = (s.vec(*(lo - self.refine_dist)), s.vec(*(hi + self.refine_dist)))
        elif opts.refine_bodies:
            raise WarpsphError(f"solver option refine_bodies={opts.refine_bodies!r}: the scene has no walls")
        boxes = opts.boxes(dim)
        self.nbox = len(boxes)
        self.boxes = wp.array([c for b in boxes for c in b] if boxes else [[0.0] * dim], dtype=s.vec, device=s.device)
        self.shifting = bool(opts.shift)
        self.ks = shift_kernels(dim, s.dtype, opts.kernel) if self.shifting else None
        self.vshift = wp.zeros(s.particles.capacity if self.shifting else 1, dtype=s.vec, device=s.device)
        self.notes = self.describe_pass(opts)

    def after_step_stages(self):
        return [Stage("shock-limited shifting", self.shift)] if self.shifting else []

    def chunk_notes(self):
        return self.notes

    @staticmethod
    def describe_pass(o):
        parts = (["shock indicator"] if o.adapt_shock else []) + (
            ["body distance" + (f" ({o.refine_bodies})" if o.refine_bodies else "")] if o.body_distance else []) \
            + ["reference spacing + grading"] + (["merge + compaction"] if o.adapt_merge else []) + \
            (["split"] if o.adapt_split else [])
        return [f"| every {o.adapt_every} steps: " + " -> ".join(parts)]

    def alloc(self, s, cap):
        if self.shifting:
            self.vshift = wp.zeros(cap, dtype=s.vec, device=s.device)

    def shift(self, s, ev=None):
        # positions only (after the step, from the last evaluation's lists): not conservative of
        # anything but the particle order, so it is kept off near shocks
        p, dev = s.particles, s.device
        launch(self.ks.shift_velocity, dim=p.n,
               inputs=[p.x, p.v, p.m, p.rho, p.h, p.tag, p.shock, s.dtype(s.opts.shock_threshold),
                       s.nb.nbr, s.nb.count, s.period, self.vshift], device=dev)
        launch(self.ks.shift_apply, dim=p.n, inputs=[s.clock, self.vshift, s.lo, s.period, p.x], device=dev)

    def chunk_limit(self, s, chunk):
        return max(1, min(chunk, s.opts.adapt_every - (s.step_count - self.last)))

    def chunk_pass(self, s):
        if s.step_count - self.last >= s.opts.adapt_every:
            self.run(s)

    @staticmethod
    def _lists(s):
        """Neighbour lists of the particles at their current positions; on several ranks over a freshly planned
        halo of the other ranks' particles, in the state they hold them (collective)."""
        if s.comm is not None:
            halo_state(s, None)
        s.nb.ensure(s.particles.capacity)
        s.update_lists()

    def run(self, s):
        """Reference spacing, merge and split (device kernels; the host reads two counts). The leapfrog's pending
        rates go with the particles (a split's daughters take their parent's, a merged particle its pair's
        mass-weighted ones) and the daughters' h bounds the next step, so no fresh evaluation follows."""
        p, ka, o, dev = s.particles, self.ka, s.opts, s.device
        self.last = s.step_count
        n = p.n
        nb = s.nb
        comm = s.comm
        # the lists of the step's last evaluation where they hold the particles as they are (the driver says so:
        # one process, the leapfrog, nothing moved since; they cover every pair's support at the present h, and
        # the kernels count pairs within it); else fresh lists, on several ranks over a fresh halo of the others'
        if not (s._lists_current and not self.shifting):
            self._lists(s)
        s._lists_current = False
        if o.adapt_shock:
            self.dmin.zero_()
            launch(ka.min_div, dim=n, inputs=[p.div_v, p.tag, self.dmin], device=dev)
            if comm is not None:
                self.dmin.assign(np.array([comm.min(float(self.dmin.numpy()[0]))]))
            launch(ka.indicator, dim=n, inputs=[p.div_v, p.tag, self.dmin, p.h, p.cs, s.dtype(1.0e-3), p.x,
                                                s.period, nb.nbr, nb.count, p.shock], device=dev)
        seg, nseg, mesh, _ = self.refine_geo
        launch(ka.target, dim=n, inputs=[p.x, p.tag, p.shock, s.dtype(self.ds_min), s.dtype(self.ds_max),
                                         s.dtype(o.shock_threshold), 1 if o.adapt_shock else 0,
                                         s.dtype(self.refine_dist), self.near[0], self.near[1],
                                         seg, nseg, mesh, self.boxes, self.nbox, p.ds], device=dev)
        tmp = self._work(s, "ds", s.dtype)
        src, dst = p.ds, tmp
        for _ in range(self.grade_passes):
            if comm is not None:
                s.halo.exchange([src], n)  # the halo's spacing of the pass before, as its owners graded it
            launch(ka.grade, dim=n, inputs=[p.x, p.h, p.tag, nb.nbr, nb.count, s.period, s.dtype(o.c_r), src, dst],
                   device=dev)
            src, dst = dst, src
        if src is not p.ds:
            self.work["ds"], p.ds = p.ds, src
        keep = self._work(s, "keep", wp.int32)
        keep.fill_(1)
        if o.adapt_merge:
            partner = self._work(s, "partner", wp.int32)
            partner_id = self._work(s, "partner_id", wp.int64)
            if comm is not None:
                # a pair may straddle two ranks: the halo's final spacing, entropy state and rates, as their
                # owners hold them, for the partner test and the merged particle
                s.halo.exchange([p.ds, s.s_prev, s.acc, s.dedt], n)
            launch(ka.merge_partner, dim=n, inputs=[p.x, p.tag, p.m, p.rho, p.ds, p.id, p.h, nb.nbr, nb.count,
                                                    s.period, 1 if p.walls else 0, p.wd, p.wn,
                                                    s.dtype(merge_factor(o.merge_factor)), s.dtype(self.rho_ref),
                                                    partner, partner_id], device=dev)
            if comm is not None:
                s.halo.exchange([partner_id], n)  # the halo's choices, as their owners made them
            launch(ka.merge_apply, dim=n, inputs=[partner, partner_id, s.period, s.lo, s.s_prev, p.x, p.v, p.m,
                                                  p.rho, p.h, p.e, p.alpha, p.id, s.dtype(s.scene.gamma), s._total,
                                                  p.p, p.cs, s.acc, s.dedt, keep], device=dev)
            if comm is not None:
                # the halo as its owners' merges left it, for the split test below
                s.halo.exchange([p.x, p.v, p.h, p.cs, keep], n)
        flag = None
        if o.adapt_split:
            # decided before the merges' compaction, on the same lists (the slots a merge emptied are passed over)
            flag = self._work(s, "flag", wp.int32)
            self.ncrowd.zero_()
            launch(ka.split_flags, dim=n, inputs=[p.tag, p.m, p.rho, p.ds, 1 if p.walls else 0, p.wd, p.x, p.h,
                                                  s.dtype(o.eta), s.dtype(o.split_crowd),
                                                  s.dtype(split_factor(s.dim, o.split_factor, o.merge_factor)),
                                                  nb.nbr, nb.count, s.period, s.dtype(self.m_floor),
                                                  s.dtype(self.rho_ref), p.v, p.cs, s.acc, s.dtype(o.cfl),
                                                  s.dtype(o.dv_cfl), keep, flag, self.ncrowd, s.dt_min],
                   device=dev)
        merged = 0
        if o.adapt_merge:
            self.flag = flag
            kept = compact(s, keep[:n], extra=[(self, "flag")] if flag is not None else ())
            flag = self.flag
            # on several ranks the counters are the whole run's, the same on every rank
            merged = int(comm.sum(n - kept)) if comm is not None else n - kept
            s.stats["merges"] += merged
            if comm is not None and kept < n:
                s.n_halo = 0  # the compaction zeroed the slots past the kept particles, the halo's among them
        if o.adapt_split:
            n = p.n
            scan, ns = flag_scan(s, flag[:n])
            splits, order = ns, None
            # the daughters' ids: s.next_id on, in the order of their parents' ids among all the pass's parents
            # (one host read of the ns parents' ids), so they are one process's on any number of ranks
            mine = np.zeros(0, dtype=np.int64)
            if ns:
                pid = wp.empty(ns, dtype=wp.int64, device=dev)
                launch(ka.flagged_ids, dim=n, inputs=[flag, scan, p.id, pid], device=dev, record=False)
                mine = pid.numpy()
            every = mine
            if comm is not None:
                # the halo's slots are zeroed first, so daughters made there start from zeros as on one process
                clear_halo(s)
                every = np.concatenate(comm.allgather(mine))
                splits = len(every)
            if ns:
                every = np.sort(every)
                order = wp.array(np.searchsorted(every, mine).astype(np.int32), dtype=wp.int32, device=dev)
                new = ns * (ka.nd - 1)
                make_room(s, new)
                launch(ka.split_apply, dim=n,
                       inputs=[flag, scan, order, n, wp.int64(s.next_id), s.dtype(o.eta), s.period, s.lo,
                               s.s_prev, p.x,
                               p.v, p.m, p.rho, p.h, p.e, p.p, p.cs, p.div_v, p.shock, p.ds, p.alpha, p.tag, p.id,
                               s.acc, s.dedt],
                       device=dev, record=False)  # a fresh scan and order
                p.n = n + new
                p.n_dev.assign(np.array([p.n], dtype=np.int32))
            s.next_id += splits * (ka.nd - 1)
            s.stats["splits"] += splits
            if o.split_crowd > 0:
                k = int(self.ncrowd.numpy()[0])
                s.stats["splits_deferred"] = s.stats.get("splits_deferred", 0) + (int(comm.sum(k)) if comm else k)
        if comm is not None:
            clear_halo(s)  # the next evaluation plans its own halo
            s.n_halo = 0
            s.n_global = int(comm.sum(p.n))

    def _work(self, s, name, dtype):
        """A work array of the pass, one slot per particle (halo included), kept from pass to pass while the
        particle arrays keep their size (so the launches recorded with it stay valid: warpsph/launches.py)."""
        a = self.work.get(name)
        if a is None or a.shape[0] != s.particles.capacity:
            a = self.work[name] = wp.empty(s.particles.capacity, dtype=dtype, device=s.device)
        return a
