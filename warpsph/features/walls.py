"""Walls: ghost particles (tag 1) inside the bodies, which mirror the fluid next to them (kernels/walls.py).

Set-up: the ghosts' wall distance (FAR for every other particle) and their volume, and the ghosts' h held to
half the ghost layer's depth, so that no ghost reaches through a body. Stages: the ghost update in every
evaluation (the mirrored state, the wall distance) and, with the shield on, the projection of any fluid
particle that crossed a wall back into the fluid (after each drift or stage).
"""
from dataclasses import dataclass

import numpy as np

from warpsph.errors import WarpsphError

from warpsph.features import Feature
from warpsph.kernels.walls import FAR, wall_kernels
from warpsph.launches import launch
from warpsph.stages import Stage


GHOST_VELOCITIES = ("fit", "shepard")


@dataclass
class WallOptions:
    """The options of walls (SolverOptions.walls; also by their flat names, SolverOptions.shield)."""
    ghost_volume_count: bool = True   # ghosts count in the number density by their volume (kernels/density.py)
    shield: float = 0.25           # closest approach to a wall, in local spacings (0: no shield)
    # the ghosts' velocity: "fit", the fluid's Shepard mean with its normal part taken from the fluid's linear fit
    # at the ghost's mirror image (no-slip: all of it); "shepard", the mean mirrored
    # (docs/decisions/ghost-velocity-fit.md)
    ghost_velocity: str = "fit"

    def validate(self):
        if not self.shield >= 0:
            raise WarpsphError(f"solver option shield={self.shield!r} must be >= 0")
        if self.ghost_velocity not in GHOST_VELOCITIES:
            raise WarpsphError(f"solver option ghost_velocity={self.ghost_velocity!r} must be one of "
                               f"{GHOST_VELOCITIES}")


class WallFeature(Feature):
    name = "walls"

    def __init__(self, walls, P, n, fields, comm=None):
        """Prepare the initial particle fields (before the particle arrays are made); on several ranks the
        ghost layer's depth is all ranks'."""
        self.walls = walls
        tag = np.asarray(P.get("tag", np.zeros(n, dtype=np.int32)))
        wd = np.asarray(P.get("wd", np.zeros(n)), dtype=np.float64).copy()
        wd[tag != 1] = FAR
        fields["wd"] = wd
        # the ghosts' h is held to half the ghost layer's depth (kernels/walls.py update)
        deep = wd[tag == 1]
        depth = float(np.abs(deep).max()) if deep.size else 0.0
        if comm is not None:
            depth = comm.max(depth)
        self.hmax = 0.5 * depth if depth > 0 else FAR
        fields.setdefault("vol", np.zeros(n))

    def attach(self, s):
        self.kw = wall_kernels(s.dim, s.dtype, s.opts.kernel)
        self.geo = self.walls.device_data(s.device)
        self.shielded = s.opts.shield > 0

    def evaluation_stages(self):
        return [Stage("walls (ghosts, wall distance)", self.update)]

    def projection(self):
        return Stage("wall projection", self.project) if self.shielded else None

    def update(self, s, ev=None):
        p, o = s.particles, s.opts
        seg, nseg, mesh, _ = self.geo
        launch(self.kw.update, dim=p.n,
               inputs=[p.x, p.tag, s.nb.nbr, s.nb.count, s.period, s.dtype(s.scene.gamma - 1.0),
                       0 if self.walls.slip else 1, 1 if o.ghost_velocity == "fit" else 0, s.hlim, s.dtype(o.skin),
                       s.dtype(self.hmax),
                       seg, nseg, mesh, s.clock,
                       p.v, p.e, p.m, p.rho, p.h, p.vol, p.wn, p.wd, s.npen], device=s.device)

    def project(self, s, ev=None):
        p = s.particles
        seg, nseg, mesh, _ = self.geo
        launch(self.kw.project, dim=p.n, inputs=[p.tag, p.wd, p.m, p.rho, p.h, seg, nseg, mesh,
                                                 s.dtype(0.5 * s.opts.shield), s.clock, p.x, s.nproj],
               device=s.device)
