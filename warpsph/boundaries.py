"""Open and driven boundaries of a scene: a supersonic inlet, outlets, and layers that carry a prescribed state
(kernels in kernels/open.py)."""
from dataclasses import dataclass

import numpy as np

from warpsph.errors import WarpsphError
from warpsph.launches import launch


@dataclass
class Inlet:
    """Supersonic inflow through the plane x = x (axis 0), coming from x < x.

    template: (k, dim) positions of one layer of the inlet lattice: the transverse components, and along
    x an offset from the layer's position (0 for a plain lattice; a layer may hold a finer sub-lattice,
    e.g. a refined band along a wall, whose rows then sit at several offsets, all within one spacing);
    spacing: the layer spacing along x; buffer: length of the inlet buffer upstream of the plane
    (at least a kernel support plus the distance the flow travels between two open passes).
    template_vol, template_h: optional (k,) volume and smoothing length of each template particle
    (default spacing^dim and h); the mass is rho * volume.
    """
    x: float
    spacing: float
    template: np.ndarray
    rho: float
    v: tuple
    e: float
    h: float
    buffer: float
    template_vol: np.ndarray = None
    template_h: np.ndarray = None

    def volumes(self, dim):
        k = len(self.template)
        if self.template_vol is None:
            return np.full(k, self.spacing ** dim)
        return np.asarray(self.template_vol, dtype=np.float64)

    def lengths(self):
        if self.template_h is None:
            return np.full(len(self.template), float(self.h))
        return np.asarray(self.template_h, dtype=np.float64)

    def min_offset(self):
        return float(np.asarray(self.template, dtype=np.float64)[:, 0].min())

    def validate(self, dim):
        t = np.asarray(self.template, dtype=np.float64)
        if t.ndim != 2 or t.shape[1] != dim or len(t) == 0:
            raise WarpsphError(f"inlet template must be a non-empty (k, {dim}) array, got shape {t.shape}")
        off = t[:, 0]
        if not np.all(np.isfinite(t)) or off.max() - off.min() >= self.spacing or abs(off).max() >= self.spacing:
            raise WarpsphError(f"inlet template x offsets must span less than one spacing ({self.spacing:g}) and lie "
                               f"within one spacing of 0; got [{off.min():g}, {off.max():g}]")
        for name in ("template_vol", "template_h"):
            a = getattr(self, name)
            if a is not None:
                a = np.asarray(a, dtype=np.float64)
                if a.shape != (len(t),) or not np.all(a > 0) or not np.all(np.isfinite(a)):
                    bad = a[~(a > 0)][:3] if a.shape == (len(t),) else a.shape
                    raise WarpsphError(f"inlet {name} must hold {len(t)} positive values, one per template "
                                       f"particle; got {bad}")
        if not (self.rho > 0 and self.e > 0 and self.h > 0 and self.spacing > 0):
            raise WarpsphError(f"inlet state needs positive rho, e, h and spacing (rho={self.rho}, e={self.e}, "
                               f"h={self.h}, spacing={self.spacing})")
        if len(self.v) != dim or not self.v[0] > 0:
            raise WarpsphError(f"inlet velocity {self.v} must have {dim} components and flow towards +x")
        if not self.buffer > 0:
            raise WarpsphError(f"inlet buffer length {self.buffer} must be positive")


@dataclass
class OpenBoundaries:
    """inlet: an Inlet or None. outlet_lo / outlet_hi: per axis the outlet plane position on the
    low / high side, or None for no outlet there. remove_after: frozen particles this far past an
    outlet plane are removed."""
    inlet: Inlet = None
    outlet_lo: tuple = None
    outlet_hi: tuple = None
    remove_after: float = 0.0

    def validate(self, dim):
        if self.inlet is not None:
            self.inlet.validate(dim)
        for name in ("outlet_lo", "outlet_hi"):
            val = getattr(self, name)
            if val is not None and len(val) != dim:
                raise WarpsphError(f"{name} needs {dim} entries (None where there is no outlet)")
        if (self.outlet_lo or self.outlet_hi) and not self.remove_after > 0:
            raise WarpsphError(f"outlets need a positive removal distance, got remove_after = {self.remove_after}")

    def planes(self, dim):
        lo = [-1e30 if (self.outlet_lo is None or self.outlet_lo[k] is None) else float(self.outlet_lo[k])
              for k in range(dim)]
        hi = [1e30 if (self.outlet_hi is None or self.outlet_hi[k] is None) else float(self.outlet_hi[k])
              for k in range(dim)]
        return lo, hi


def open_lengths(dx, eta, skin, travel_max=0.25):
    """Lengths for an inlet/outlet set-up at lattice spacing dx: the neighbour search radius, the flow
    travel allowed between two open passes (40 spacings, at most travel_max), the inlet buffer
    (search radius + travel) and how far past an outlet frozen particles are kept."""
    from warpsph.kernels.common import SUPPORT
    reach = SUPPORT * eta * dx * skin
    travel = min(40.0 * dx, travel_max)
    return reach, travel, reach + travel, 2.0 * reach + 2.0 * dx


@dataclass
class MovingShock:
    """A driven boundary's state (DrivenBoundary.state) about a planar shock moving at constant speed, set on the
    device by the library before every evaluation: the state `behind` where n . x < offset + speed t, `ahead`
    elsewhere, with m = rho vol. normal: the n (any length, dim components); behind, ahead: (rho, velocity,
    p); void: ((lo, hi), ...) a box where the layers' particles carry no mass (a body the layers drift over
    between two refills), or None. Example, the double Mach reflection's incident shock
    x_s(y, t) = 1/6 + (y + 20 t) / sqrt(3): normal (1, -1/sqrt(3)), offset 1/6, speed 20/sqrt(3)."""
    normal: tuple
    offset: float
    speed: float
    behind: tuple
    ahead: tuple
    gamma: float = 1.4
    void: tuple = None

    def validate(self, dim):
        if len(self.normal) != dim or not any(float(c) != 0 for c in self.normal):
            raise WarpsphError(f"MovingShock.normal = {self.normal!r} must have {dim} components, not all zero")
        for name in ("behind", "ahead"):
            st = getattr(self, name)
            if len(st) != 3 or len(st[1]) != dim or not (float(st[0]) > 0 and float(st[2]) > 0):
                raise WarpsphError(f"MovingShock.{name} = {st!r} must be (rho > 0, velocity of {dim} components, "
                                   f"p > 0)")
        if self.void is not None and (len(self.void) != dim or any(not hi > lo for lo, hi in self.void)):
            raise WarpsphError(f"MovingShock.void must hold {dim} (lo, hi) pairs with hi > lo, got {self.void}")

    def __call__(self, solver):
        from warpsph.kernels.open import open_kernels
        s = solver
        p = s.particles
        launch(open_kernels(s.dim, s.dtype).drive_moving_shock, dim=p.n,
               inputs=[p.x, p.tag, p.vol, s.clock] + self._packed(s.dim, s.dtype, s.vec) + [p.v, p.e, p.rho, p.m],
               device=s.device)

    def _packed(self, dim, dt, vec):
        """The kernel's constant arguments, built once per precision (the same objects every step, so the recorded
        launch matches them by identity, warpsph/launches.py)."""
        import warp as wp
        cache = self.__dict__.setdefault("_packed_args", {})
        key = (dim, dt)
        if key not in cache:
            g1 = float(self.gamma) - 1.0
            (rb, vb, pb), (ra, va, pa) = self.behind, self.ahead
            n3 = [float(c) for c in self.normal] + [0.0] * (3 - dim)
            big = 1e30
            lo = [lo_ for lo_, _ in self.void] if self.void is not None else [big] * dim
            hi = [hi_ for _, hi_ in self.void] if self.void is not None else [-big] * dim
            cache[key] = [wp.vec3d(*n3), wp.float64(self.offset), wp.float64(self.speed),
                          dt(rb), vec(*vb), dt(pb / (g1 * rb)), dt(ra), vec(*va), dt(pa / (g1 * ra)),
                          vec(*lo), vec(*hi), 1 if self.void is not None else 0]
        return cache[key]


@dataclass
class DrivenBoundary:
    """Boundary layers whose particles (tag 5) carry a prescribed state (an exact solution).

    state: what sets rho, v, e and m = rho vol of every tag-5 particle on the device before each force
    evaluation: a MovingShock (launched by the library), or any callable(solver) that launches its own kernel,
    reading the time from the device clock (`solver.clock`), not from the host: on the CPU backend a chunk's step
    is captured once and replayed (the `capture` option), so the callable runs once a chunk. Driven particles move
    with the velocity they are given.
    box: ((lo_0, hi_0), ...) the region of the fluid, or None. With a box, a fluid particle that
    leaves it becomes driven and a driven particle that enters it becomes fluid (a device pass after
    every step), so gas flows in and out through the layers.
    refill: callable(t) -> dict of numpy arrays (x, v, e, rho, m, h, vol) for the layers at time t,
    or None. With refill, after every chunk of steps all driven particles are removed and the
    layers are laid down afresh at the current time, so the layers never run dry or pile up.
    travel: how far a layer may move between two refills; speed: the layers' largest speed. The
    solver ends each chunk before the layers have moved farther than that.
    """
    state: object
    box: tuple = None
    refill: object = None
    travel: float = 0.0
    speed: float = 0.0

    def validate(self, dim):
        if not callable(self.state):
            raise WarpsphError("DrivenBoundary.state must be a MovingShock or callable(solver)")
        if isinstance(self.state, MovingShock):
            self.state.validate(dim)
        if self.box is not None and (len(self.box) != dim or any(not hi > lo for lo, hi in self.box)):
            raise WarpsphError(f"DrivenBoundary.box must hold {dim} (lo, hi) pairs with hi > lo, got {self.box}")
        if self.refill is not None:
            if not callable(self.refill):
                raise WarpsphError("DrivenBoundary.refill must be callable(t)")
            if not (self.travel > 0 and self.speed >= 0):
                raise WarpsphError(f"a refilled driven boundary needs travel > 0 and speed >= 0 "
                                   f"(travel={self.travel}, speed={self.speed})")
