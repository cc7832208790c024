"""Open boundaries: a supersonic inlet that emits layers of a template (tag 4 until they cross the inlet
plane) and outlets past which the fluid freezes (tag 2) and is removed (kernels/open.py).

Stage after each step: retag the particles that crossed the inlet or an outlet plane. Pass between chunks:
remove the frozen outflow far past the outlets (compaction) and refill the inlet's buffer with whole layers.
Chunk limit: the buffer must not run dry before the next pass.
"""
import math

import numpy as np
import warp as wp

from warpsph.features import Feature, compact, make_room
from warpsph.kernels.common import SUPPORT
from warpsph.launches import launch
from warpsph.stages import Stage


class OpenFeature(Feature):
    name = "open"

    def __init__(self, s):
        self.open = o = s.scene.open
        lo, hi = o.planes(s.dim)
        self.out_lo, self.out_hi = s.vec(*lo), s.vec(*hi)
        ra = o.remove_after
        self.rm_lo = s.vec(*[v - ra for v in lo])
        self.rm_hi = s.vec(*[v + ra for v in hi])
        inl = o.inlet
        self.x_in = s.dtype(inl.x if inl is not None else -1e30)
        if inl is not None:
            self.template = wp.array(np.asarray(inl.template, dtype=np.float64), dtype=s.vec, device=s.device)
            self.template_vol = wp.array(inl.volumes(s.dim), dtype=s.dtype, device=s.device)
            self.template_h = wp.array(inl.lengths(), dtype=s.dtype, device=s.device)
            self.inlet_off = inl.min_offset()
            self.inlet_hmax = float(inl.lengths().max())
        self.tail = wp.zeros(1, dtype=s.dtype, device=s.device)
        s.stats.update({"inflow": 0, "outflow": 0})

    def after_step_stages(self):
        return [Stage("open boundaries (inlet -> fluid, fluid -> outlet)", self.convert)]

    def chunk_notes(self):
        return ["| each chunk: remove outflow (compaction), emit inflow layers"]

    def convert(self, s, ev=None):
        p = s.particles
        launch(s.kc.convert, dim=p.n, inputs=[p.x, self.x_in, self.out_lo, self.out_hi, p.tag], device=s.device)

    def chunk_limit(self, s, chunk):
        inl = self.open.inlet
        if inl is None:
            return chunk
        # the inlet buffer must not run dry before the next open pass
        travel = inl.buffer - 2.0 * SUPPORT * self.inlet_hmax * s.opts.skin - 2.0 * inl.spacing
        return max(1, min(chunk, int(travel / (inl.v[0] * s.dt_last * 1.5))))

    def chunk_pass(self, s):
        """Remove frozen outflow far past the outlets (compaction) and refill the inlet buffer."""
        p, ko, dev = s.particles, s.kc, s.device
        o = self.open
        if (o.outlet_lo or o.outlet_hi) and p.n > 0:
            n = p.n
            keep = wp.empty(n, dtype=wp.int32, device=dev)
            launch(ko.keep_flags, dim=n, inputs=[p.x, p.tag, self.rm_lo, self.rm_hi, keep], device=dev, record=False)
            gone = n - compact(s, keep)
            s.stats["outflow"] += s.comm.sum(gone) if s.comm is not None else gone
        inl = o.inlet
        if inl is None:
            return
        self.tail.fill_(s.dtype(1e30))
        launch(ko.inlet_tail, dim=p.n, inputs=[p.x, p.tag, self.tail], device=dev)
        tail = float(self.tail.numpy()[0])
        if s.comm is not None:
            tail = s.comm.min(tail)  # the inlet's last layer on any rank: every rank emits the same layers
        if tail >= 1e29:
            tail = inl.x  # the buffer ran empty (cannot happen with the chunk limit): refill from the plane
        else:
            tail -= self.inlet_off  # the last layer's base (its template's most upstream offset lies below it)
        layers = int(math.floor((tail - (inl.x - inl.buffer)) / inl.spacing + 1e-9))
        if layers <= 0:
            return
        per = len(inl.template)
        new = layers * per
        make_room(s, new)
        o_ = s.opts
        launch(ko.emit, dim=new,
               inputs=[p.n, per, s.dtype(tail - inl.spacing), s.dtype(inl.spacing), self.template,
                       s.vec(*inl.v), s.dtype(inl.e), s.dtype(inl.rho), self.template_vol,
                       self.template_h, s.dtype(o_.alpha_min if o_.switch else o_.alpha_max),
                       wp.int64(s.next_id), p.x, p.v, p.e, p.rho, p.m, p.h, p.alpha, p.tag, p.id, p.div_v],
               device=dev)
        s.next_id += new
        s.stats["inflow"] += new
        p.n += new
        p.n_dev.assign(np.array([p.n], dtype=np.int32))
        if s.comm is not None:
            # every rank made the same layers with the same ids (those one process gives them): each keeps the
            # particles in its cells
            from warpsph.domains import keep_owned
            keep_owned(s, p.n - new)
