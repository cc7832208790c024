"""Python side of the neighbour search (see kernels/grid.py for the method)."""
import numpy as np
import warp as wp

from warpsph.kernels.common import SUPPORT
from warpsph.kernels.grid import STATUS_PERIOD_TOO_SMALL, SUB_CAP, SUB_CAP_GATHER, SUB_CPU, SUB_CUDA, grid_kernels
from warpsph.kernels.grid_fine import grid_fine_kernels
from warpsph.kernels.grid_half import grid_half_kernels
from warpsph.kernels.grid_reuse import reuse_kernels
from warpsph.launches import forget, launch


H_RANGE_RUN = 64  # h values each thread of the h-range pass reduces before its atomic
# list reuse: a build is due once any h comes within this factor of the largest h its list still holds (its reach,
# kernels/grid_reuse.py): room for h to grow inside the next evaluation (a time step moves h by 1e-4 to 1e-2 of itself)
REUSE_ROOM = 1.05


def _table(dim, period, extent, R0, size, budget):
    """Buckets per axis of a table for cells of R0 / size, at most `budget` buckets in all."""
    dalloc = [1, 1, 1]
    for d in range(dim):
        if period[d] > 0:
            dalloc[d] = max(1, int(np.floor(size * period[d] / R0)) * 2)
        else:
            dalloc[d] = max(2 * size + 1, int(np.ceil(size * extent[d] / R0)) + 2 * size + 1)
    open_axes = [d for d in range(dim) if period[d] <= 0]
    total = int(np.prod(dalloc))
    if total > budget and open_axes:
        fixed = int(np.prod([dalloc[d] for d in range(dim) if period[d] > 0]))
        per = max(2 * size + 1, int((budget / max(fixed, 1)) ** (1.0 / len(open_axes))))
        for d in open_axes:
            dalloc[d] = min(dalloc[d], per)
    total = int(np.prod(dalloc))
    if total > budget:
        f = (budget / total) ** (1.0 / dim)
        for d in range(dim):
            lo = 1 if period[d] > 0 else 2 * size + 1
            dalloc[d] = max(lo, int(dalloc[d] * f))
    return dalloc


class NeighborSearch:
    """Fixed-stride neighbour lists rebuilt on the device with no host round trip.

    period: per-axis period length (0 for an open axis); origin: the box's low corner on periodic
    axes (any value on open ones); h_hint and extent size the hash table at set-up.
    gather: each thread lists its own pairs (CUDA's build, the default there; on the CPU for tests): cells of the
    search radius while h spreads over at most a factor 2, beyond it cells narrowed down to R / cap
    (kernels/grid_fine.py; cap: SUB_CAP_GATHER[dim] unless given). Else (the CPU's default) each pair is found once
    (kernels/grid_half.py).
    reuse: keep a list while it holds every pair (kernels/grid_reuse.py): `update(..., reuse=True)` decides
    on the device and builds only where due; `reach` then bounds each h (kernels/density.py). Every other update
    builds. `builds` counts (builds, evaluations) of the reusing updates.
    """

    def __init__(self, dim, dtype, capacity, period, origin, extent, h_hint, skin=1.15, kmax=None,
                 device=None, sub=None, gather=None, cap=None, reuse=False):
        self.dim, self.dtype = dim, dtype
        self.device = wp.get_device(device)
        self.gather = self.device.is_cuda if gather is None else bool(gather)
        self.k = grid_kernels(dim, dtype)
        self.kh = None if self.gather else grid_half_kernels(dim, dtype)  # the lists of sub > 1
        self.kf = grid_fine_kernels(dim, dtype) if self.gather else None
        self.vec = wp.types.vector(dim, dtype)
        self.period = self.vec(*[float(p) for p in period])
        self.origin = self.vec(*[float(o) for o in origin])
        self.skin = float(skin)
        self.capacity = int(capacity)
        self.kmax = int(kmax) if kmax else {1: 16, 2: 64, 3: 192}[dim]
        R0 = SUPPORT * h_hint * self.skin
        # cells per search radius: measured best per backend (kernels/grid.py); tests set both
        self.sub = SUB = int(sub) if sub else (SUB_CUDA if self.gather else SUB_CPU)
        if SUB > 1 and self.gather:
            # the gather's cells start at the search radius and narrow only where h spreads
            raise ValueError(f"sub = {SUB}: the gather build starts from cells of the search radius (sub = 1)")
        # a spread of h narrows the cells (kernels/grid.py setup) down to R / sub_cap; the lists stay exact. An
        # explicit sub = 1 keeps the cells at R (the renderer's gathers scan 3 per axis)
        if self.gather:
            self.sub_cap = (int(cap) if cap else SUB_CAP_GATHER[dim]) if sub is None else 1
        else:
            self.sub_cap = max(SUB, SUB_CAP[dim]) if SUB > 1 else SUB
        # the table: cells of R / SUB at the starting h (periodic axes with room for h to halve), at most about three
        # buckets per particle (wider cells when capped: slower queries, same lists). The gather's table is sized for
        # the narrowest cells it may take, within one bucket a particle (a bucket is 12 B: 33 B a particle more in
        # the 4M box at three), and never smaller than its table for cells of R
        dalloc = _table(dim, period, extent, R0, SUB, max(64, 3 * self.capacity))
        if self.gather and self.sub_cap > 1:
            wide = int(np.prod(dalloc))
            dalloc = _table(dim, period, extent, R0, self.sub_cap, max(64, wide, self.capacity))
        self.dalloc = wp.vec3i(*dalloc)
        self.table = int(np.prod(dalloc))
        dev = self.device
        self.hrange = wp.zeros(2, dtype=dtype, device=dev)  # (largest h, smallest h), found by each sort
        self.subs = wp.zeros(1, dtype=wp.int32, device=dev)
        self._hrange0 = wp.array([0.0, np.finfo(np.float32).max], dtype=dtype, device=dev)
        self.rmax = wp.zeros(1, dtype=dtype, device=dev)
        self.width = wp.zeros(1, dtype=self.vec, device=dev)
        self.dims = wp.zeros(1, dtype=wp.vec3i, device=dev)
        self.status = wp.zeros(1, dtype=wp.int32, device=dev)
        self.start = wp.zeros(self.table, dtype=wp.int32, device=dev)
        self.end = wp.zeros(self.table, dtype=wp.int32, device=dev)
        self.hcell = wp.zeros(self.table if self.sub_cap > 1 else 1, dtype=wp.float32, device=dev)
        self.maxcount = wp.zeros(1, dtype=wp.int32, device=dev)
        self.reuse = bool(reuse)
        self.kr = reuse_kernels(dim, dtype) if self.reuse else None
        self.stale = wp.ones(1, dtype=wp.int32, device=dev)  # 1: the next update builds (always, without reuse)
        self.dmax = wp.zeros(1, dtype=dtype, device=dev)
        self.builds = wp.zeros(2, dtype=wp.int32, device=dev)
        self.fold = wp.zeros(1, dtype=wp.int32, device=dev)
        self._alloc(self.capacity)

    def _alloc(self, capacity):
        dev = self.device
        forget()  # the commands recorded with the old arrays can match no launch again
        self.capacity = capacity
        self.keys = wp.zeros(2 * capacity, dtype=wp.int32, device=dev)
        self.idx = wp.zeros(2 * capacity, dtype=wp.int32, device=dev)
        # indexed nbr[k, a] everywhere: column-major on CUDA (neighbouring threads read neighbouring words), and on
        # the CPU a transposed view of row-major storage, so that its one thread walks each list through contiguous
        # memory (the 3D step 9 % faster: docs/decisions/cpu-pair-loops.md)
        if dev.is_cuda:
            self.nbr = self.nbr_rows = wp.zeros((self.kmax, capacity), dtype=wp.int32, device=dev)
        else:
            # the storage kept by name as well (a view's own capacity does not count it: warpsph.estimate)
            self.nbr_rows = wp.zeros((capacity, self.kmax), dtype=wp.int32, device=dev)
            self.nbr = self.nbr_rows.transpose()
        self.count = wp.zeros(capacity, dtype=wp.int32, device=dev)
        if self.reuse:
            # the positions and h of the last build, the moves since and the largest h each list holds
            self.x0 = wp.zeros(capacity, dtype=self.vec, device=dev)
            self.h0 = wp.zeros(capacity, dtype=self.dtype, device=dev)
            self.delta = wp.zeros(capacity, dtype=self.vec, device=dev)
            self.moved = wp.zeros(capacity, dtype=self.dtype, device=dev)
            self.reach = wp.zeros(capacity, dtype=self.dtype, device=dev)
            # each bucket's box of the moves (kernels/grid_reuse.py)
            self.box_lo = wp.zeros(self.table, dtype=self.vec, device=dev)
            self.box_hi = wp.zeros(self.table, dtype=self.vec, device=dev)
            self.stale.fill_(1)
        if dev.is_cuda:
            # the radix sort's scratch grown here, for every count up to the capacity: a sort inside a captured step
            # must not grow it there (NVIDIA/warp issue 1373; docs/decisions/step-capture.md)
            wp.utils.radix_sort_pairs(self.keys, self.idx, capacity)

    def ensure(self, capacity, kmax=None):
        if kmax is not None and kmax != self.kmax:
            self.kmax = int(kmax)
            self._alloc(max(capacity, self.capacity))
        elif capacity > self.capacity:
            self._alloc(capacity)

    def sort(self, x, h, n):
        """Bucket the first n particles; afterwards idx[s] is the particle at sorted position s."""
        k, dev = self.k, self.device
        wp.copy(self.hrange, self._hrange0)
        stride = min(n, max(1024, (n + H_RANGE_RUN - 1) // H_RANGE_RUN))  # each thread reduces n / stride h
        launch(k.h_range, dim=stride, inputs=[h, n, stride, self.hrange], device=dev)
        launch(k.setup, dim=1, inputs=[self.hrange, self.dtype(self.skin), self.period, self.dalloc,
                                       self.width, self.dims, self.status, self.rmax, self.sub, self.sub_cap,
                                       self.subs],
               device=dev)
        launch(k.assign, dim=n, inputs=[x, self.origin, self.width, self.dims, self.keys, self.idx],
               device=dev)
        if self.sub_cap > 1:
            self.hcell.zero_()
            launch(k.bucket_h, dim=n, inputs=[self.keys, h, self.hcell], device=dev)
        wp.utils.radix_sort_pairs(self.keys, self.idx, n)
        self.start.zero_()
        self.end.zero_()
        launch(k.ranges, dim=n, inputs=[self.keys, n, self.start, self.end], device=dev)

    def mark_sorted(self, n):
        """After the particle data was permuted into sorted order, the sorted order is the identity."""
        launch(self.k.identity_index, dim=n, inputs=[self.idx], device=self.device)

    def force(self):
        """The next update builds (the particle set or order changed, or a chunk starts: see warpsph.driver)."""
        self.stale.fill_(1)

    def build(self, x, h, n, halo=0):
        """Fill nbr/count for the first n particles (call sort first; the halo particles after them, sorted too, are
        listed as neighbours). On the CPU each pair is found once (kernels/grid_half.py); the gather lists from
        cells of the search radius or, where h spreads (subs > 1, decided on the device), from narrower ones: both
        are launched, and the one not chosen returns at once."""
        if self.sub == 1:
            launch(self.k.build_plain, dim=n,
                   inputs=[x, h, self.dtype(self.skin), self.period, self.origin, self.width, self.dims,
                           self.start, self.end, self.idx, self.kmax, self.nbr, self.count, self.maxcount,
                           self.subs, self.stale],
                   device=self.device)
            if self.sub_cap > 1:
                launch(self.kf.build_fine, dim=n,
                       inputs=[x, h, self.dtype(self.skin), self.period, self.origin, self.width, self.dims,
                               self.start, self.end, self.idx, self.kmax, self.rmax, self.subs, self.hcell,
                               self.nbr, self.count, self.maxcount, self.stale], device=self.device)
        else:
            if self.reuse:
                launch(self.kh.zero_count, dim=n, inputs=[self.stale, self.count], device=self.device)
            else:
                self.count.zero_()
            launch(self.kh.build_half, dim=n + halo,
                   inputs=[x, h, self.dtype(self.skin), self.period, self.origin, self.width, self.dims,
                           self.start, self.end, self.idx, n, self.kmax, self.rmax, self.subs, self.hcell, self.nbr,
                           self.count, self.stale], device=self.device)
            launch(self.kh.finish, dim=n, inputs=[self.kmax, self.count, self.maxcount, self.stale],
                   device=self.device)

    def prune(self, x, h, n):
        """Drop the listed pairs outside the kernel support at the current x and h."""
        launch(self.k.prune, dim=n, inputs=[x, h, self.period, self.nbr, self.count], device=self.device)

    def update(self, x, h, n, halo=0, reuse=False):
        """Lists for the first n particles among the first n + halo (a rank's halo follows its own particles:
        warpsph.domains). reuse (with the search's reuse on, and no halo): keep the lists where they still hold
        every pair, decided on the device."""
        kr, dev = self.kr, self.device
        self.sort(x, h, n + halo)
        if self.reuse:
            if reuse and not halo:
                self.fold.zero_()
                launch(kr.moves, dim=n, inputs=[x, self.x0, self.period, self.origin, self.width, self.dims, self.delta,
                                                self.moved, self.dmax, self.fold], device=dev)
                launch(kr.boxes, dim=n, inputs=[self.keys, self.idx, n, self.delta, self.box_lo, self.box_hi],
                       device=dev)
                launch(kr.reach, dim=n,
                       inputs=[x, self.origin, self.width, self.dims, self.subs, h, self.h0, self.delta, self.moved,
                               self.dmax, self.start, self.end, self.box_lo, self.box_hi, self.hrange, self.period,
                               self.fold, self.dtype(self.skin), self.dtype(REUSE_ROOM), self.reach, self.stale],
                       device=dev)
            else:
                self.stale.fill_(1)
        self.build(x, h, n, halo)
        if self.reuse:
            launch(kr.commit, dim=n + halo, inputs=[x, h, self.dtype(self.skin), self.stale, self.x0, self.h0,
                                                     self.reach], device=dev)
            launch(kr.close, dim=1, inputs=[self.stale, self.dmax, self.builds], device=dev)

    def check(self):
        """Host-side check (a synchronisation): raises if a list overflowed or a period is too short."""
        st = int(self.status.numpy()[0])
        mc = int(self.maxcount.numpy()[0])
        return st, mc

    def status_message(self, st):
        if st & STATUS_PERIOD_TOO_SMALL:
            return ("a periodic axis is shorter than twice the kernel's search radius "
                    "(2 x support x h x skin); use a longer period or more particles across it")
        return ""

    def pairs_numpy(self, n):
        """The neighbour lists as a list of sets (tests and debugging only)."""
        nbr = self.nbr.numpy()
        cnt = self.count.numpy()[:n]
        return [set(nbr[: cnt[a], a].tolist()) for a in range(n)]
