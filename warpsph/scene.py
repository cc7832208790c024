"""Scene: everything a run needs (domain, gas, initial particles, times, solver options)."""
import math
from dataclasses import MISSING, dataclass, field, fields

import numpy as np

from warpsph.errors import WarpsphError
from warpsph.features.adaptivity import AdaptOptions
from warpsph.features.walls import WallOptions
from warpsph.kernels.common import KERNEL_NAMES

FORCE_PASSES = ("auto", "half", "gather", "packed")

# eta that keeps the summation-density bias on lattices below 0.5 % in 1D-3D (tests/test_density.py)
DEFAULT_ETA = {"cubic": 1.2, "wendland2": 1.6, "wendland4": 1.5}


@dataclass(init=False)
class SolverOptions:
    """Numerical parameters; defaults are MAGMA2's (Rosswog 2020) where MAGMA2 has one."""
    kernel: str = "cubic"          # cubic | wendland2 | wendland4 (support 2h for all)
    eta: float = 0.0               # h = eta * (number density)^(-1/d); 0: the kernel's default
    h_tol: float = 1.0e-5          # Newton tolerance on |dh|/h
    h_iterations: int = 4          # Newton passes per force evaluation (converged particles skip)
    h_envelope: float = 0.0        # raise h to max_b (h_b - s r_ab) over fluid neighbours, slope s (0: off; 0.1 for
    #                                adaptive runs: see kernels/density.py)
    h_envelope_passes: int = 6     # neighbour rings the envelope spreads over per evaluation
    h_max: float = 0.0             # largest h (0: none; periodic boxes cap h at period / (4.6 skin))
    cfl: float = 0.3
    dv_cfl: float = 0.5            # also dt <= dv_cfl c_a / |a_a|: a step changes v by at most dv_cfl sound speeds
    #                                (0: off; docs/decisions/velocity-change-limit.md)
    dt_max: float = math.inf
    dt_floor: float = 1.0e-12      # a time step below this stops the run
    alpha_min: float = 0.1
    alpha_max: float = 1.0
    beta: float = 2.0
    alpha_u: float = 0.05          # artificial conductivity
    eps: float = 0.01
    eta_crit: float = 0.3
    eta_fold: float = 0.2
    switch: bool = True            # entropy-based dissipation switch; False: alpha = alpha_max
    l0: float = math.log(1.0e-4)
    l1: float = math.log(5.0e-2)
    decay: float = 30.0            # alpha decays to alpha_min on decay * h / c
    reconstruction: int = 2        # 0: none, 1: linear, 2: quadratic (MAGMA2)
    integrator: str = "auto"       # "rk2" (TVD-RK2, two evaluations a step), "kdk" (leapfrog, one) or "auto"
    #                                (the leapfrog; a failure is redone, and the run goes on, with TVD-RK2)
    fallback_steps: int = 400      # "auto": redo a failure from at least this many steps before it (the states just
    #                                before a leapfrog failure are spoiled already: 100 was not enough on the airfoil)
    energy: str = "total"          # integrate E = e + v^2/2 ("total", exactly conservative) or e ("internal")
    dual_energy: float = 1.0e-2    # with "total": integrate e where e < dual_energy * v^2/2 (0: never)
    skin: float = 1.15             # neighbour-list radius factor over max(R_a, R_b)
    kmax: int = 0                  # neighbours per particle stored (0: chosen from dim)
    reorder_every: int = 10        # steps between reordering particle data by cell
    prune: bool = False            # after the density pass, cut the lists to the kernel support
    list_reuse: bool = False       # keep a neighbour list for later evaluations while it holds every pair (one
    #                                process; docs/decisions/list-reuse.md)
    force_pass: str = "auto"       # "half" (each pair once, the CPU's), "gather" (one thread a particle, CUDA's),
    #                                "packed" (the gather reading packed neighbour records, kernels/records.py) or
    #                                "auto" (half on the CPU, gather on CUDA); the same rates to round-off
    # the options of the features live with them (warpsph.features): walls.WallOptions (shield,
    # ghost_volume_count) and adaptivity.AdaptOptions (ds_min, ds_max, c_r, ...); SolverOptions takes and gives
    # them by their flat names as well (opts.ds_min, SolverOptions(ds_min=...), -o ds_min=...)
    walls: WallOptions = field(default_factory=WallOptions)
    # adaptive resolution (off unless adapt = True); what is off is not launched
    adapt: bool = False
    adaptivity: AdaptOptions = field(default_factory=AdaptOptions)
    precision: str = "float64"
    fast_math: bool = False        # CUDA float32 only: approximate division, sqrt and exp in the pair passes
    capture: bool = True           # the CPU backend: launch a chunk's step once into Warp's operation stream
    #                                and replay it (the same answer, bit for bit); false: every step from Python

    def __init__(self, **kw):
        for f in fields(self):
            object.__setattr__(self, f.name, f.default_factory() if f.default_factory is not MISSING else f.default)
        for k, v in kw.items():
            if k not in _CORE and k not in _FEATURE:
                raise WarpsphError(f"unknown solver option {k!r}; options are {sorted(_CORE | set(_FEATURE))}")
            setattr(self, k, v)
        if self.eta == 0 and self.kernel in KERNEL_NAMES:
            self.eta = DEFAULT_ETA[self.kernel]

    def __getattr__(self, name):
        # only for names not found on the object itself: a feature's option by its flat name
        group = _FEATURE.get(name)
        if group is None or group not in self.__dict__:
            raise AttributeError(f"SolverOptions has no option {name!r}")
        return getattr(self.__dict__[group], name)

    def __setattr__(self, name, value):
        group = _FEATURE.get(name)
        if group is not None:
            setattr(self.__dict__[group], name, value)
        else:
            object.__setattr__(self, name, value)

    def update(self, **kw):
        names = (_CORE | set(_FEATURE)) - set(_GROUPS)
        for k, v in kw.items():
            if k not in names:
                raise WarpsphError(f"unknown solver option {k!r}; options are {sorted(names)}")
            if isinstance(getattr(self, k), bool):
                if isinstance(v, str):  # bool("false") is True: read the text as -p/-o values are read
                    from warpsph.params import parse_value
                    w = parse_value(v)
                    if not (isinstance(w, bool) or w in (0, 1)):
                        raise WarpsphError(f"solver option {k}={v!r} must be true or false")
                    v = w
                setattr(self, k, bool(v))
            elif k == "refine_boxes":
                if isinstance(v, str):
                    raise WarpsphError(f"solver option refine_boxes={v!r}: give (lo, hi) pairs of corners; text is "
                                       f"read on the command line (-o refine_boxes=\"x0 y0 x1 y1; ...\")")
                try:
                    setattr(self, k, tuple((tuple(lo), tuple(hi)) for lo, hi in v))
                except (TypeError, ValueError):
                    raise WarpsphError(f"solver option refine_boxes={v!r}: give (lo, hi) pairs of corners") from None
            else:
                setattr(self, k, type(getattr(self, k))(v))
        self.validate()
        return self

    def boxes(self, dim=None):
        """refine_boxes as a list of (lo, hi) tuples of floats (AdaptOptions.boxes)."""
        return self.adaptivity.boxes(dim)

    def validate(self):
        if self.kernel not in KERNEL_NAMES:
            raise WarpsphError(f"solver option kernel={self.kernel!r} is not one of {KERNEL_NAMES}")
        if self.eta == 0:
            self.eta = DEFAULT_ETA[self.kernel]
        if self.precision not in ("float32", "float64"):
            raise WarpsphError(f"precision={self.precision!r}: use float32 or float64")
        for name in ("eta", "cfl", "h_tol", "skin", "beta", "decay"):
            if not getattr(self, name) > 0:
                raise WarpsphError(f"solver option {name}={getattr(self, name)!r} must be positive")
        if not (math.isfinite(self.dv_cfl) and self.dv_cfl >= 0):
            raise WarpsphError(f"solver option dv_cfl={self.dv_cfl!r} must be a number >= 0 (0: no velocity-change "
                               f"limit on dt)")
        if self.integrator not in ("rk2", "kdk", "auto"):
            raise WarpsphError(f"integrator={self.integrator!r} must be 'rk2', 'kdk' or 'auto'")
        if self.energy not in ("total", "internal"):
            raise WarpsphError(f"energy={self.energy!r} must be 'total' or 'internal'")
        if self.force_pass not in FORCE_PASSES:
            raise WarpsphError(f"solver option force_pass={self.force_pass!r} must be one of "
                               f"{', '.join(repr(f) for f in FORCE_PASSES)}")
        if self.reconstruction not in (0, 1, 2):
            raise WarpsphError(f"reconstruction={self.reconstruction!r} must be 0, 1 or 2")
        self.walls.validate()
        if self.adapt:
            self.adaptivity.validate()
        if not (isinstance(self.fallback_steps, int) and self.fallback_steps >= 1):
            raise WarpsphError(f"fallback_steps={self.fallback_steps!r} must be a positive integer")
        if not 0 <= self.h_envelope < 1:
            raise WarpsphError(f"h_envelope={self.h_envelope!r} must lie in [0, 1) (a slope of h per unit distance; "
                               f"0: off)")
        if self.h_envelope and self.h_envelope_passes < 1:
            raise WarpsphError(f"h_envelope_passes={self.h_envelope_passes!r} must be at least 1")
        if self.h_iterations < 1:
            raise WarpsphError(f"h_iterations={self.h_iterations!r} must be at least 1")
        for name in ("prune", "fast_math", "capture", "adapt", "list_reuse"):
            if not isinstance(getattr(self, name), (bool, int)) or getattr(self, name) not in (0, 1):
                raise WarpsphError(f"solver option {name}={getattr(self, name)!r} must be true or false")
        if self.list_reuse and self.prune:
            raise WarpsphError("solver options list_reuse=true and prune=true exclude each other: a pruned list "
                               "holds only the pairs of one evaluation")
        if not (0 <= self.alpha_min <= self.alpha_max):
            raise WarpsphError(f"need 0 <= alpha_min ({self.alpha_min}) <= alpha_max ({self.alpha_max})")


_GROUPS = ("walls", "adaptivity")
_CORE = {f.name for f in fields(SolverOptions)}
_FEATURE = {f.name: "walls" for f in fields(WallOptions)} | {f.name: "adaptivity" for f in fields(AdaptOptions)}


@dataclass
class Scene:
    """A simulation set-up.

    particles: dict of numpy arrays; required x (N x dim), v (N x dim), m, e, and either h (initial
    guess) or nothing (h is guessed from the mean spacing); optional id, tag.
    domain: ((lo_0, hi_0), ...) per axis. periodic: per axis. Particles must lie inside the domain
    on non-periodic axes (the domain bounds where particles may be at t = 0).
    """
    name: str
    dim: int
    particles: dict
    domain: tuple
    periodic: tuple = None
    gamma: float = 1.4
    t_end: float = 1.0
    output_dt: float = None
    # the time the particles' state belongs to (a scene may start from an exact solution at t > 0)
    t_start: float = 0.0
    # the region pictures show by default, ((lo, hi), ...) per axis (None: all the fluid), e.g. a shock
    # tube's [0, 1] without the lattice that extends it
    view: tuple = None
    options: SolverOptions = field(default_factory=SolverOptions)
    params: dict = field(default_factory=dict)
    exact: object = None          # optional callable(x_np, t) -> dict(rho=, u=, p=) for analysis
    # when the particles carry an intended pressure "p": after the initial density solve set
    # e = p / ((gamma - 1) rho_SPH), so the smoothed density of a jump leaves no pressure blip
    pressure_from_initial_density: bool = False
    walls: object = None          # warpsph.bodies.Walls (ghost particles tagged 1 in `particles`)
    open: object = None           # warpsph.boundaries.OpenBoundaries (inlet particles tagged 4)
    # warpsph.boundaries.DrivenBoundary: layers of particles (tag 5) whose state the scene sets on
    # the device before every force evaluation, e.g. from an exact solution (double Mach reflection)
    driven: object = None
    notes: str = ""

    def __post_init__(self):
        if self.periodic is None:
            self.periodic = (False,) * self.dim
        self.periodic = tuple(bool(p) for p in self.periodic)

    def output_times(self):
        if self.output_dt is None or self.output_dt <= 0:
            return [self.t_end]
        n = int(math.floor((self.t_end - self.t_start) / self.output_dt + 1e-9))
        times = [self.t_start + self.output_dt * (k + 1) for k in range(n)]
        if not times or times[-1] < self.t_end * (1 - 1e-12):
            times.append(self.t_end)
        return times

    @property
    def period(self):
        return tuple((hi - lo) if per else 0.0 for (lo, hi), per in zip(self.domain, self.periodic))

    def validate(self):
        if self.dim not in (1, 2, 3):
            raise WarpsphError(f"dim must be 1, 2 or 3, got {self.dim!r}")
        if not (isinstance(self.gamma, (int, float)) and self.gamma > 1.0):
            raise WarpsphError(f"gamma must be > 1 for an ideal gas, got gamma = {self.gamma!r}")
        if not self.t_end > 0:
            raise WarpsphError(f"t_end must be positive, got {self.t_end!r}")
        if not (math.isfinite(self.t_start) and 0.0 <= self.t_start < self.t_end):
            raise WarpsphError(f"t_start = {self.t_start!r} must be >= 0 and below t_end = {self.t_end!r}")
        if len(self.domain) != self.dim or len(self.periodic) != self.dim:
            raise WarpsphError(f"domain and periodic need {self.dim} entries (dim = {self.dim})")
        for k, (lo, hi) in enumerate(self.domain):
            if not hi > lo:
                raise WarpsphError(f"domain axis {k}: upper bound {hi} must exceed lower bound {lo}")
        P = self.particles
        for key in ("x", "v", "m", "e"):
            if key not in P:
                raise WarpsphError(f"scene {self.name!r}: initial particles lack field {key!r}")
        x = np.asarray(P["x"], dtype=np.float64).reshape(len(P["m"]), -1)
        n = x.shape[0]
        if n == 0:
            raise WarpsphError(f"scene {self.name!r} has no particles")
        if x.shape[1] != self.dim:
            raise WarpsphError(f"x has {x.shape[1]} components but dim = {self.dim}")
        _positive(P["m"], "mass m", P)
        _positive(P["e"], "internal energy e (so pressure p)", P)
        if "rho" in P:
            _positive(P["rho"], "density rho", P)
        if "p" in P:
            _positive(P["p"], "pressure p", P)
        if "h" in P:
            _positive(P["h"], "smoothing length h", P)
        for name in ("x", "v", "m", "e"):
            if not np.all(np.isfinite(np.asarray(P[name], dtype=np.float64))):
                raise WarpsphError(f"initial field {name!r} holds NaN or infinite values")
        for k, ((lo, hi), per) in enumerate(zip(self.domain, self.periodic)):
            if per:
                continue
            bad = np.nonzero((x[:, k] < lo) | (x[:, k] > hi))[0]
            if bad.size:
                i = bad[0]
                raise WarpsphError(
                    f"{bad.size} particle(s) lie outside the non-periodic domain on axis {k} "
                    f"[{lo}, {hi}]; first: index {i} at x[{k}] = {float(x[i, k])!r}")
        tag = np.asarray(P.get("tag", np.zeros(n, dtype=np.int32)))
        if np.any(tag == 1):
            if self.walls is None:
                raise WarpsphError(f"scene {self.name!r} has ghost particles (tag 1) but no walls")
            for key in ("wn", "vol"):
                if key not in P:
                    raise WarpsphError(f"scene {self.name!r}: ghost particles need field {key!r}")
        elif self.walls is not None:
            raise WarpsphError(f"scene {self.name!r} has walls but no ghost particles (tag 1)")
        if self.open is not None:
            self.open.validate(self.dim)
        if self.driven is not None:
            from warpsph.boundaries import DrivenBoundary
            if not isinstance(self.driven, DrivenBoundary):
                raise WarpsphError(f"scene {self.name!r}: driven must be a warpsph.boundaries.DrivenBoundary")
            self.driven.validate(self.dim)
        self.options.validate()


def _positive(arr, label, P):
    a = np.asarray(arr, dtype=np.float64)
    bad = np.nonzero(~(a > 0))[0]
    if bad.size:
        i = bad[0]
        raise WarpsphError(f"initial {label} must be positive: {bad.size} particle(s) fail, "
                           f"first index {i} with value {float(a.flat[i])!r}")
