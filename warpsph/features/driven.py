"""Driven boundaries: layers of particles (tag 5) that carry a prescribed state (warpsph.boundaries.
DrivenBoundary), such as the exact post-shock state around the double Mach reflection.

Stage in every evaluation: the scene's state function sets the layers' state. After each step (with a box):
particles that leave the fluid's box become driven and driven ones that enter it become fluid. Pass between
chunks (with refill): once the layers have moved half their travel since they were last laid down (every chunk
where the layers' speed is not given), every driven particle is removed and the layers are laid down afresh at the
current time. Chunk limit (with refill): the layers may not move farther than their travel between two refills.
Refilling after every chunk, as before, took 43 % of the adaptive double Mach reflection's wall time on an H100
(chunks of 5 steps, between adaptivity passes; the refill's host work and compaction about 16 ms each at 2.7e5
particles). The time of the last refill is part of the restart state (warpsph.state), so a restart refills when
the straight run does.
"""
import numpy as np
import warp as wp

from warpsph.features import Feature, compact, make_room
from warpsph.kernels.walls import FAR
from warpsph.launches import launch
from warpsph.particles import TAG_DRIVEN
from warpsph.stages import Stage


class DrivenFeature(Feature):
    name = "driven"

    def __init__(self, s):
        self.driven = d = s.scene.driven
        if d.box is not None:
            self.box_lo = s.vec(*[lo for lo, _ in d.box])
            self.box_hi = s.vec(*[hi for _, hi in d.box])
        self.refills = d.refill is not None
        self.t_refill = None  # the time the layers were last laid down (None: the run's start)
        if self.refills:
            s.stats.update({"refills": 0})
            self.chunk_pass = self.refill_due

    def evaluation_stages(self):
        return [Stage("driven boundary", self.state)]

    def after_step_stages(self):
        return [Stage("driven layers <-> fluid", self.convert)] if self.driven.box is not None else []

    def chunk_notes(self):
        return (["| between chunks, once the driven layers moved half their travel: lay them down afresh"]
                if self.refills else [])

    def state(self, s, ev=None):
        self.driven.state(s)

    def convert(self, s, ev=None):
        p = s.particles
        launch(s.kc.driven_convert, dim=p.n, inputs=[p.x, self.box_lo, self.box_hi, p.m, p.rho, p.tag, p.vol],
               device=s.device)

    def moved(self, s):
        """How far the layers may have moved since they were last laid down."""
        if self.t_refill is None:
            self.t_refill = s.time
        return self.driven.speed * (s.time - self.t_refill)

    def chunk_limit(self, s, chunk):
        d = self.driven
        if self.refills and d.speed > 0:
            left = d.travel - self.moved(s)
            return max(1, min(chunk, int(left / (d.speed * s.dt_last))))
        return chunk

    def refill_due(self, s):
        """The pass between chunks: refill once the layers have moved half their travel (every chunk where their
        speed is not given)."""
        d = self.driven
        if d.speed <= 0 or self.moved(s) >= 0.5 * d.travel:
            self.refill(s)

    def refill(self, s):
        """Remove every driven particle and lay the driven layers down afresh at the current time."""
        p, dev = s.particles, s.device
        keep = wp.empty(p.n, dtype=wp.int32, device=dev)
        launch(s.kc.keep_untagged, dim=p.n, inputs=[p.tag, TAG_DRIVEN, keep], device=dev, record=False)
        compact(s, keep)
        new = dict(self.driven.refill(s.time))
        k = len(np.asarray(new["m"]))
        new.setdefault("tag", np.full(k, TAG_DRIVEN, dtype=np.int32))
        new.setdefault("alpha", s.opts.alpha_min if s.opts.switch else s.opts.alpha_max)
        new.setdefault("wd", FAR)
        new["id"] = s.next_id + np.arange(k, dtype=np.int64)
        s.next_id += k
        if s.comm is not None:
            # every rank laid down the same layers with the same ids: each keeps those in its cells
            from warpsph.domains import local_particles
            x = np.asarray(new["x"], dtype=np.float64).reshape(k, s.dim)
            new = local_particles(new, s.decomposition.owners(x), s.comm.rank)
            k = len(np.asarray(new["id"]))
        make_room(s, k)
        p.append_numpy(**new)
        s.stats["refills"] += 1
        self.t_refill = s.time
