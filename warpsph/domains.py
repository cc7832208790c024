"""Domain decomposition for runs on several ranks (warpsph.mpi): who owns a particle, which others it sees.

- `Decomposition`: the scene's box in cells near cubes (2^b_k per axis, more bits on a longer axis), ordered
  along a Morton curve and cut into one run of cells per rank with about equal particle counts. It is cut afresh
  when the largest rank holds more than REBALANCE times the mean (moving shocks shift the load).
- `Halo`: each evaluation, every rank sends the particles another rank's lists can pair with its own: those
  within the search radius of one of that rank's particles, or whose own radius reaches one of them (decided on
  cells: each particle marks the cells its radius reaches). They fill the slots after the receiver's own; later
  exchanges in the same evaluation send the fields a pass computed to the same slots.
- `migrate`: between chunks of steps, particles that left their rank's cells move to their new owner with
  every array that travels with them.
Owned particles are the solver's first `particles.n`; halo particles follow them and are never updated there.
"""
import time

import numpy as np
import warp as wp

from warpsph.errors import WarpsphError
from warpsph.state import travelling

REBALANCE = 1.1  # re-cut when the largest rank holds more than this times the mean


def cell_index(x, lo, ext, periodic, n):
    """Per-axis cell of each point in a box of n cells per axis: periodic axes wrap, points outside an open axis
    count in its edge cells."""
    f = (x - lo) / ext
    f = np.where(periodic, f - np.floor(f), f)
    return np.clip((f * n).astype(np.int64), 0, n - 1)


class Decomposition:
    def __init__(self, dim, domain, periodic, size):
        self.dim, self.size = int(dim), int(size)
        self.lo = np.array([lo for lo, _ in domain], dtype=np.float64)
        self.ext = np.array([hi - lo for lo, hi in domain], dtype=np.float64)
        self.periodic = np.array([bool(p) for p in (periodic or (False,) * dim)])
        if np.any(~(self.ext > 0)):
            raise WarpsphError(f"the scene's domain {domain} has an empty axis: it cannot be decomposed")
        # about 64 cells per rank (at least 256, at most 2^20), near cubes: a long axis gets more bits than a short
        # one, so that the curve's first cuts go across the long axis (a tube is cut into slabs along it)
        total = min(max(64 * self.size, 256), 1 << 20)
        cell = (float(np.prod(self.ext)) / total) ** (1.0 / self.dim)
        self.bits = np.maximum(0, np.round(np.log2(self.ext / cell))).astype(np.int64)
        while self.bits.sum() > 20:
            self.bits[np.argmax(self.bits)] -= 1
        self.nbits = int(self.bits.sum())
        self.owner = None

    def codes(self, x):
        """Morton code of each point's cell (points outside the box on an open axis count in its edge cells).
        Level by level from the finest, each axis that still has bits there gives the next bit of the code."""
        x = np.asarray(x, dtype=np.float64).reshape(-1, self.dim)
        c = cell_index(x, self.lo, self.ext, self.periodic, np.left_shift(1, self.bits))
        code = np.zeros(len(x), dtype=np.int64)
        pos = 0
        for b in range(int(self.bits.max()) if self.dim else 0):
            for d in range(self.dim):
                if b < self.bits[d]:
                    code |= ((c[:, d] >> b) & 1) << pos
                    pos += 1
        return code

    def histogram(self, x):
        return np.bincount(self.codes(x), minlength=1 << self.nbits).astype(np.int64)

    def cut(self, hist):
        """Cut the curve into `size` runs of about equal count (hist: the particles per cell, all ranks')."""
        occupied = int(np.count_nonzero(hist))
        if occupied < self.size:
            raise WarpsphError(f"{self.size} ranks for a scene whose particles fill only {occupied} of the "
                               f"decomposition's cells ({int(hist.sum())} particles): use at most {occupied} ranks")
        cum = np.cumsum(hist)
        total = cum[-1]
        # cell k goes to the rank whose share of the count holds the cell's middle particle
        mid = cum - 0.5 * hist
        owner = np.minimum((mid * self.size / total).astype(np.int64), self.size - 1)
        # every rank gets at least one occupied cell (a cluster may hold more than a rank's share)
        occ = np.nonzero(hist)[0]
        ranks = owner[occ]
        if len(np.unique(ranks)) < self.size:
            split = np.array_split(occ, self.size)
            for r, cells in enumerate(split):
                owner[cells] = r
            # empty cells follow the occupied cell before them
            last = np.maximum.accumulate(np.where(hist > 0, np.arange(len(hist)), 0))
            owner = owner[last]
        self.owner = owner
        return owner

    def owners(self, x):
        return self.owner[self.codes(x)]


class Halo:
    """The halo of one rank: which owned particles go to which rank, and how many come from each."""

    def __init__(self, comm, dim, domain, periodic):
        self.comm, self.dim = comm, dim
        self.lo = np.array([lo for lo, _ in domain], dtype=np.float64)
        self.ext = np.array([hi - lo for lo, hi in domain], dtype=np.float64)
        self.periodic = [bool(p) for p in (periodic or (False,) * dim)]
        self.send = [np.zeros(0, dtype=np.int64)] * comm.size
        self.n_halo = 0

    def _cells(self, x, w):
        n = np.maximum(1, np.floor(self.ext / w).astype(np.int64))
        while np.prod(n) > (1 << 22):  # at most 4M cells (wider cells stay correct)
            n = np.maximum(1, n // 2)
        c = cell_index(x, self.lo, self.ext, self.periodic, n)
        return c, tuple(int(k) for k in n), float(np.min(self.ext / n))

    def _widen(self, mask, k):
        """The cells within k cells of a marked one (per axis; periodic axes wrap)."""
        out = mask
        for _ in range(int(k)):
            for d in range(self.dim):
                if out.shape[d] == 1:
                    continue
                up = np.roll(out, 1, axis=d)
                dn = np.roll(out, -1, axis=d)
                if not self.periodic[d]:
                    idx = [slice(None)] * self.dim
                    idx[d] = 0
                    up[tuple(idx)] = False
                    idx[d] = -1
                    dn[tuple(idx)] = False
                out = out | up | dn
        return out

    def plan(self, x, R):
        """Collective: the send lists for owned positions x (n x dim) with search radii R (n). A particle j is
        sent to rank r where it lies within R_i of one of r's particles i, or one of them lies within R_j of
        it (lists pair a and b within max(R_a, R_b)). Both are decided on a grid of cells: each particle's
        reach is its radius in cells, and the cells a rank's particles reach are marked."""
        comm = self.comm
        t0 = time.perf_counter()
        x = np.asarray(x, dtype=np.float64).reshape(-1, self.dim)
        R = np.asarray(R, dtype=np.float64)
        lo_hi = comm.max(np.array([-float(R.min()) if len(R) else -np.inf, float(R.max()) if len(R) else 0.0]))
        rmin, rmax = -float(lo_hi[0]), float(lo_hi[1])
        c, shape, width = self._cells(x, max(rmin, rmax / 8.0))
        reach = np.maximum(1, np.ceil(R / width - 1e-12).astype(np.int64))
        flat = np.ravel_multi_index(tuple(c.T), shape) if len(x) else np.zeros(0, dtype=np.int64)
        own = np.zeros(int(np.prod(shape)), dtype=bool)
        own[flat] = True
        own = own.reshape(shape)
        K = int(reach.max()) if len(reach) else 1
        marks = [np.zeros(own.size, dtype=bool) for _ in range(K + 1)]
        for k in np.unique(reach):
            marks[k][flat[reach == k]] = True
        # the cells this rank's particles reach, widened in turn (Horner: the widest reach is widened K times)
        wanted = np.zeros(shape, dtype=bool)
        for k in range(K, 0, -1):
            wanted = self._widen(wanted | marks[k].reshape(shape), 1)
        masks = comm.allgather((np.packbits(wanted.ravel()), np.packbits(own.ravel())))
        classes = [(k, np.nonzero(reach == k)[0]) for k in np.unique(reach)]
        send = []
        for r in range(comm.size):
            if r == comm.rank:
                send.append(np.zeros(0, dtype=np.int64))
                continue
            need = np.unpackbits(masks[r][0], count=own.size).astype(bool)[flat]
            near = np.unpackbits(masks[r][1], count=own.size).astype(bool).reshape(shape)
            k_done = 0
            for k, sel in classes:  # r's cells within k cells of this rank's particles of reach k
                near = self._widen(near, k - k_done)
                k_done = k
                need[sel] |= near.ravel()[flat[sel]]
            send.append(np.nonzero(need)[0])
        self.send = send
        comm.stats["plan_s"] += time.perf_counter() - t0

    def exchange(self, arrays, n_own, reserve=None):
        """Collective: send the owned rows of each array on the send lists; the rows received fill the slots
        n_own .. n_own + n_halo, in rank order. `reserve(n_halo)` (the first exchange after a plan) makes room
        for them first."""
        comm = self.comm
        t0 = time.perf_counter()
        host = [a[:n_own].numpy() for a in arrays]  # on CUDA a copy of the owned rows only
        out = comm.alltoall([[h[q] for h in host] for q in self.send])
        if reserve is not None:
            self.n_halo = int(sum(len(o[0]) for r, o in enumerate(out) if r != comm.rank))
            comm.stats["halo"] = max(comm.stats["halo"], self.n_halo)
            reserve(self.n_halo)
            arrays = reserve.arrays() if hasattr(reserve, "arrays") else arrays
        for k, a in enumerate(arrays):
            parts = [o[k] for r, o in enumerate(out) if r != comm.rank and len(o[k])]
            if not parts:
                continue
            write_rows(a, n_own, np.ascontiguousarray(np.concatenate(parts)))
        comm.stats["exchanges"] += 1
        comm.stats["exchange_s"] += time.perf_counter() - t0


def plan_halo(s):
    """Collective: this rank's halo for its particles' search radii (support x skin x h)."""
    from warpsph.kernels.common import SUPPORT
    p = s.particles
    R = p.h.numpy()[: p.n].astype(np.float64) * (SUPPORT * s.opts.skin * 1.001)
    s.halo.plan(p.x.numpy()[: p.n].reshape(p.n, s.dim), R)


class Reserve:
    """Room for a freshly planned halo (the arrays may be reallocated: `arrays` looks them up again)."""

    def __init__(self, s, names):
        self.s, self.names = s, names

    def __call__(self, n_halo):
        ensure_capacity(self.s, self.s.particles.n + n_halo)
        self.s.n_halo = n_halo

    def arrays(self):
        return [getattr(o, name) for o, name in self.names]


def global_dt(s):
    """Collective: the next step's dt limit, the smallest of all ranks'."""
    s.dt_min.assign(np.array([s.comm.min(float(s.dt_min.numpy()[0]))]))


def write_rows(a, start, rows):
    """Copy host rows into a device array's rows start .. start + len(rows)."""
    if a.device.is_cpu:
        a.numpy()[start: start + len(rows)] = rows
        return
    per = int(np.prod(a.shape[1:])) if a.ndim > 1 else 1
    tmp = wp.array(rows, dtype=a.dtype, device=a.device)
    if a.ndim > 1:
        a, tmp = a.flatten(), tmp.flatten()
    wp.copy(a, tmp, dest_offset=start * per, count=len(rows) * per)


def migrate(s):
    """Collective, between chunks: particles outside their rank's cells move to their owner (the cut is redone
    first where the load is out of balance). Returns the largest rank's count over the mean."""
    comm, dec, p = s.comm, s.decomposition, s.particles
    n = p.n
    x = p.x.numpy()[:n].reshape(n, s.dim)
    counts = comm.allgather(n)
    s.n_global = int(sum(counts))
    imbalance = max(counts) / max(np.mean(counts), 1e-300)
    if imbalance > REBALANCE:
        dec.cut(comm.sum(dec.histogram(x)))
        s.stats["recuts"] = s.stats.get("recuts", 0) + 1
    owner = dec.owners(x)
    moving = owner != comm.rank
    if not comm.any(bool(np.any(moving))):
        return imbalance
    arrays = travelling(s)
    host = [getattr(o, name).numpy()[:n].copy() for o, name in arrays]
    out = comm.alltoall([[h[owner == r] for h in host] for r in range(comm.size)])
    keep = ~moving
    new = []
    for k in range(len(arrays)):
        parts = [host[k][keep]] + [o[k] for r, o in enumerate(out) if r != comm.rank]
        new.append(np.concatenate(parts))
    m = len(new[0])
    ensure_capacity(s, m)
    for (o, name), rows in zip(arrays, new):
        write_rows(getattr(o, name), 0, rows)
    p.n = m
    p.n_dev.assign(np.array([m], dtype=np.int32))
    counts = comm.allgather(m)
    s.n_global = int(sum(counts))
    return max(counts) / max(np.mean(counts), 1e-300)


def clear_halo(s):
    """Zero the halo's slots (between chunks, before the passes that make particles there): a new particle then
    starts from the same zeros as on one process, never from a halo particle's leftovers."""
    p = s.particles
    if s.n_halo:
        for o, name in travelling(s):
            a = getattr(o, name)
            a[p.n: p.n + s.n_halo].zero_()
    s.n_halo = 0


def keep_owned(s, start):
    """Drop the particles from `start` on that lie outside this rank's cells (new particles every rank made)."""
    from warpsph.features import compact
    p = s.particles
    x = p.x.numpy()[start: p.n].reshape(-1, s.dim)
    flags = np.ones(p.n, dtype=np.int32)
    flags[start:] = s.decomposition.owners(x) == s.comm.rank
    compact(s, wp.array(flags, dtype=wp.int32, device=s.device))
    s.n_global = int(s.comm.sum(p.n))


def ensure_capacity(s, n):
    """Room for n particles (owned and halo) in every per-particle array, keeping what they hold: the halo is
    planned inside a step, where the leapfrog's half-step copies are live."""
    from warpsph.features import grow
    p = s.particles
    if n <= p.capacity:
        return
    cap_old = p.capacity
    saved = {k: a for k, a in vars(s).items() if isinstance(a, wp.array) and a.shape and a.shape[0] == cap_old}
    stale = s._stale
    grow(s, int(n * 1.25) + 64)
    for k, old in saved.items():
        new = getattr(s, k)
        if new is not old and new.shape[0] > old.shape[0]:
            if new.ndim > 1:
                wp.copy(new.flatten(), old.flatten(), count=old.size)
            else:
                wp.copy(new, old, count=old.shape[0])
    s._stale = stale
    s._ckpt_cap = -1


def local_particles(particles, owner, rank):
    """The rows of a scene's particle dict that this rank owns."""
    n = len(np.asarray(particles["m"]))
    sel = np.nonzero(owner == rank)[0]
    out = {}
    for k, v in particles.items():
        a = np.asarray(v)
        out[k] = a[sel] if (a.ndim >= 1 and a.shape[0] == n) else v
    return out


def split_scene(scene, comm):
    """This rank's part of a scene (every rank builds the whole scene; the cut is the same on all of them)."""
    import dataclasses
    dec = Decomposition(scene.dim, scene.domain, scene.periodic, comm.size)
    x = np.asarray(scene.particles["x"], dtype=np.float64).reshape(-1, scene.dim)
    dec.cut(dec.histogram(x))
    parts = dict(scene.particles)
    if "id" not in parts:
        parts["id"] = np.arange(len(x), dtype=np.int64)  # the ids one process gives them
    local = dataclasses.replace(scene, particles=local_particles(parts, dec.owners(x), comm.rank))
    return local, dec


def read_local_snapshot(s, path, attrs):
    """Collective: this rank's rows of the snapshot at `path` (attrs: its attributes, warpsph.io.load_attrs), with
    the cut made for its particles. A snapshot written in parts is read in parts: each rank reads the positions of
    every R-th part for the cut (the cells' counts summed over the ranks), then, whole, only the parts that hold
    particles of its cells, and keeps those; no rank reads or holds the whole snapshot. A snapshot of one process
    is one file: every rank reads it and keeps its rows."""
    from warpsph import io
    comm, dec = s.comm, s.decomposition
    parts = attrs.get("parts")
    if not parts:
        return local_snapshot(s, io.load(path))
    mine = range(comm.rank, len(parts), comm.size)
    xs = {k: np.asarray(io.load_part(path, *parts[k], names=("x",))["x"], dtype=np.float64).reshape(-1, s.dim)
          for k in mine}
    hist = np.zeros(1 << dec.nbits, dtype=np.int64)
    for x in xs.values():
        hist += dec.histogram(x)
    dec.cut(comm.sum(hist))
    holders = {}
    for h in comm.allgather({k: np.unique(dec.owners(x)).tolist() for k, x in xs.items()}):
        holders.update(h)
    read = []
    for k in range(len(parts)):
        if comm.rank in holders[k]:
            q = io.load_part(path, *parts[k])
            sel = dec.owners(np.asarray(q["x"], dtype=np.float64).reshape(-1, s.dim)) == comm.rank
            read.append({f: v[sel] for f, v in q.items()})
    return io.join_parts(read)


def local_snapshot(s, snap):
    """This rank's rows of a snapshot written on any number of ranks, with the cut made for its particles."""
    dec = s.decomposition
    x = np.asarray(snap["x"], dtype=np.float64).reshape(-1, s.dim)
    dec.cut(dec.histogram(x))
    return local_particles({k: v for k, v in snap.items() if k != "attrs"}, dec.owners(x), s.comm.rank)
