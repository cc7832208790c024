"""The features a scene may have, each in its own module: walls (ghost particles), open boundaries (inlet and
outlets), driven boundaries (layers that carry a prescribed state) and adaptivity (split and merge).

A feature object is built by the solver when the scene has the feature and gives the solver
- its stages inside an evaluation (`evaluation_stages`) and after each step (`after_step_stages`), as
  warpsph.stages.Stage entries;
- its limit on the length of a chunk of steps (`chunk_limit(solver, chunk)`: the steps it allows, or the
  chunk unchanged);
- its pass between chunks (`chunk_pass(solver)`, or None where it has none);
- its lines for the stage list (`chunk_notes`);
- its own work arrays, sized with the solver's (`alloc`).
The particle creation and removal that three of them share (prefix-sum compaction, larger arrays, fresh ids)
is below.
"""
import numpy as np
import warp as wp

from warpsph.launches import launch
from warpsph.stages import spare

GROW = 1.1  # particle arrays are sized (and regrown) to this factor over the live count


class Feature:
    name = ""

    def evaluation_stages(self):
        return []

    def after_step_stages(self):
        return []

    def chunk_limit(self, s, chunk):
        return chunk

    chunk_pass = None

    def alloc(self, s, cap):
        """Size the feature's own per-particle work arrays for `cap` particles (with the solver's)."""

    def chunk_notes(self):
        return []


def flag_scan(s, flag):
    """Exclusive prefix sum of an int32 flag per live particle, and the flags' total (one host read)."""
    n = s.particles.n
    scan = wp.empty(n, dtype=wp.int32, device=s.device)
    wp.utils.array_scan(flag, scan, inclusive=False)
    launch(s.kc.count_kept, dim=1, inputs=[flag, scan, n, s._cnt], device=s.device, record=False)  # a fresh scan
    return scan, int(s._cnt.numpy()[0])


def compact(s, keep, extra=()):
    """Keep the particles whose flag is set, in order (prefix sum + gather); `extra` names more per-particle arrays
    ((object, attribute) pairs) that go along. Returns the count."""
    p, dev = s.particles, s.device
    scan, kept = flag_scan(s, keep)
    if kept < p.n:
        # one index array per capacity (the permutes' launches recorded with it stay valid)
        idx = getattr(s, "_compact_idx", None)
        if idx is None or idx.shape[0] != p.capacity:
            idx = s._compact_idx = wp.empty(p.capacity, dtype=wp.int32, device=dev)
        launch(s.kc.compact_index, dim=p.n, inputs=[keep, scan, idx], device=dev, record=False)
        p.n = kept
        p.n_dev.assign(np.array([kept], dtype=np.int32))
        p.permute(idx, extra=s.carried() + list(extra), spare=lambda o, n: spare(s, o, n))
    return kept


def grow(s, capacity):
    """Larger particle arrays (inflow, splits): fields, neighbour lists and work arrays."""
    from warpsph.state import alloc_work
    p = s.particles
    carried = [(o, name, getattr(o, name)) for o, name in s.carried()]
    stale = s._stale
    p.grow(capacity)
    s.nb.ensure(p.capacity)
    alloc_work(s, p.capacity)  # fresh work arrays; the carried ones (the leapfrog's rates among them) are copied
    for o, name, old in carried:
        wp.copy(getattr(o, name), old, count=min(old.shape[0], getattr(o, name).shape[0]))
    s._stale = stale


def make_room(s, new):
    """Grow the arrays if `new` more particles do not fit."""
    p = s.particles
    if p.n + new > p.capacity:
        grow(s, int((p.n + new) * GROW) + 64)
