"""Shock tube: a Riemann problem between two uniform states, compared with the exact solution.

Particles sit on regular lattices at cell centres on each side of x0 (x = x0 - dx/2, x0 - 3dx/2, ...
and x0 + dx_R/2, ...), all with the same mass: nx particles per unit length on the left, the right
spacing follows from the density ratio. The lattices run on past [0, 1] far enough that nothing
from the free ends can reach [0, 1] by t_end, so inside [0, 1] the tube behaves as an infinite one
and the exact Riemann solution applies. In 2D and 3D the tube is periodic across, `layers`
left-state particles wide (the right state gets the row count that keeps masses equal).

The start-up is one rule for every Riemann problem (`startup_time`): the particles start from the exact
solution at the time t_start its fastest signal has crossed two spacings of the coarser lattice, when the
waves have by then split the initial density jump into smaller ones (Sod, a single rarefaction, strong
density ratios); otherwise (colliding streams, two rarefactions, a strong shock into gas of the same
density, a lone contact) from the sharp jump at t = 0. The start-up takes at most a tenth of t_end. Summation density cannot represent a sharp
equal-mass jump: the particles next to it get a smeared density, so a wrong entropy, and the error grows
with the density ratio across the jump. Each gas is placed by its cumulative mass outward from the
contact, so masses stay equal and the far lattices sit where the undisturbed gas has carried them. Sod at
nx = 400: L1(rho) 7.4e-3 sharp, 3.6e-3 with the rule (2D: 8.5e-3 and 7.6e-3); the measured families are in
benchmarks/riemann_startup.py. `t_start = 0` forces the sharp start, a positive value that start time.
`smooth` > 0 (in left spacings) instead spreads the jump in rho, u and p over a tanh of that width at
t = 0. The initial internal energy is set from the intended pressure and the summation density, so no
start carries a pressure blip.

`masses = "volume"` instead puts both states on the left state's lattice (in 2D/3D `layers` rows across
on both sides) with masses rho(x) dx^d: the start that volume-based adaptivity keeps.
"""
import math

import numpy as np

from warpsph.errors import WarpsphError
from warpsph.exact.riemann import exact_riemann
from warpsph.scene import DEFAULT_ETA, Scene, SolverOptions


def _state(name, s):
    try:
        r, u, p = (float(v) for v in s)
    except (TypeError, ValueError):
        raise WarpsphError(f"{name} must be three numbers rho,u,p; got {s!r}") from None
    if not (r > 0 and p > 0):
        raise WarpsphError(f"{name} state needs positive density and pressure; got rho = {r}, p = {p}")
    return r, u, p


def _march(x0, direction, length, rho_of, line_mass, s_far, w, span=None, breaks=()):
    """Particle centres on one side of x0 holding equal mass per line: x = x0 -+ s/2, -+ 3s/2, ... in
    a uniform state, the cumulative-mass inverse inside the smoothed jump (or, given `span`, inside the
    non-uniform stretch of that length next to x0, whose density jumps at `breaks`: the integration grid
    brackets each so that the cumulative mass is exact across it)."""
    n = int(math.ceil(length / s_far)) + 2
    if w <= 0 and span is None:
        return x0 + direction * (np.arange(n) + 0.5) * s_far
    span = min(length, 40.0 * w + 4 * s_far if span is None else span)
    d = np.linspace(0.0, span, 200001)
    eps = 1e-9 * span
    b = np.array([direction * (xb - x0) for xb in breaks])
    b = b[(b > eps) & (b < span - eps)]
    # start just off x0, which may itself be a jump (the contact the gas marches from)
    grid = x0 + direction * np.unique(np.concatenate([[eps], d[1:], b - eps, b + eps]))
    rho = rho_of(grid)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.abs(np.diff(grid)))])
    targets = (np.arange(n) + 0.5) * line_mass
    inside = targets <= cum[-1]
    xs = np.empty(n)
    xs[inside] = np.interp(targets[inside], cum, grid)
    # beyond the smoothing zone the state is uniform: continue the lattice at the far spacing
    k_out = np.nonzero(~inside)[0]
    if k_out.size:
        last = xs[k_out[0] - 1]
        xs[k_out] = last + direction * (np.arange(1, k_out.size + 1)) * s_far
    return xs


def _march_1d(x0, extL, extR, rho_of, m, sL, sR, w):
    """1D: one cumulative-mass march from a far-left cell centre through the smoothed jump. The tanh
    profile's mass deficit left of x0 equals its excess right of x0, so both far lattices land
    exactly on their cell centres x0 -+ (k + 1/2) s."""
    nL = int(math.ceil((x0 + extL) / sL))
    nR = int(math.ceil((1.0 - x0 + extR) / sR))
    span = 40.0 * w + 4.0 * max(sL, sR)
    kz = int(math.ceil(span / sL))            # left particles inside the zone, marched
    a = x0 - kz * sL                          # zone start: a cell face of the left lattice
    b = x0 + span
    grid = np.linspace(a, b, 400001)
    rho = rho_of(grid)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.diff(grid))])
    k = np.arange(int(cum[-1] / m))
    xz = np.interp((k + 0.5) * m, cum, grid)
    left_far = x0 - (np.arange(kz, nL) + 0.5) * sL
    zl, zr = xz[xz < x0], xz[xz >= x0]
    # continue the right lattice from the last marched particle at the far spacing
    start = zr[-1] if zr.size else x0 - 0.5 * sR
    right_far = start + (np.arange(1, nR - zr.size + 1)) * sR
    return np.concatenate([zl[::-1], left_far]), np.concatenate([zr, right_far])


def max_signal_speed(left, right, gamma, t):
    """Largest |u| + c and wave speed in the exact solution (sizes the lattice extension)."""
    sol = exact_riemann(left, right, gamma)
    s = np.linspace(-200.0, 200.0, 40001)
    rho, u, p = sol.sample(0.5 + s * t, t, 0.5)
    ok = rho > 0
    c = np.sqrt(gamma * p[ok] / rho[ok])
    return float(np.max(np.abs(u[ok]) + c))


def startup_time(sol, spacing, smax, t_end, spacings=2.0):
    """The default start: the exact solution at the time its fastest signal has crossed `spacings` particle
    spacings of the coarser lattice (`spacing`), when that solution's largest density jump across a shock or the contact is
    smaller than the initial one; else the sharp jump at t = 0 (returns 0).

    Summation density cannot hold a sharp jump between equal-mass lattices: the particles next to it get
    a smeared density, hence a wrong entropy once e is set from the pressure, and the error grows with the
    density ratio across the jump. Starting a little after t = 0 hands the solver the smaller jumps the
    waves have already split the initial one into (Sod: 8 becomes 2.1 at the shock and 1.6 at the contact;
    a single rarefaction: no jump at all). Where the waves carry larger jumps than the initial state (two
    colliding streams, a strong shock into gas of the same density) the sharp start is kept. The start-up
    takes at most a tenth of t_end (at coarse resolution, or where the light gas has few particles: Sod in
    1D below nx = 366); it is a start-up, not a shortcut."""
    rl, rr = sol.left[0], sol.right[0]
    if not sol.largest_density_jump() < max(rl / rr, rr / rl):
        return 0.0
    t_s = spacings * spacing / smax
    return min(t_s, 0.1 * t_end)


def scene(left=(1.0, 0.0, 1.0), right=(0.125, 0.0, 0.1), x0=0.5, gamma=1.4, nx=400, t_end=0.2, dim=1,
          layers=16, output_dt=0.0, kernel="cubic", eta=0.0, reconstruction=2, smooth=None, masses="equal",
          t_start=None):
    left, right = _state("left", left), _state("right", right)
    nx, dim, layers = int(nx), int(dim), int(layers)
    if nx < 4:
        raise WarpsphError(f"nx = {nx} is too small; use at least 4 particles per unit length")
    if dim not in (1, 2, 3):
        raise WarpsphError(f"dim must be 1, 2 or 3, got {dim}")
    if gamma <= 1:
        raise WarpsphError(f"gamma must be > 1, got {gamma}")
    # cubic spline: eta = 1.1 in 1D (sharper fronts, lattice density bias 4e-4 instead of 1.8e-3),
    # 1.15 in 2D (bias 8e-4; 1.1 gives 1.8e-3); L1(rho) of Sod at nx = 400: 3.3e-3 (1D), 6.4e-3 (2D)
    if not float(eta):
        eta = {1: 1.1, 2: 1.15}.get(int(dim), 1.2) if kernel == "cubic" else DEFAULT_ETA.get(kernel, 1.2)
    eta = float(eta)
    rl, ul, pl = left
    rr, ur, pr = right
    smooth = 0.0 if smooth is None else float(smooth)
    if smooth < 0:
        raise WarpsphError(f"smooth must be >= 0, got {smooth}")
    sL = 1.0 / nx
    if dim == 1:
        Ly, nyR = 0.0, 1
        m = rl * sL
        sxR = m / rr
        syR = 0.0
    else:
        Ly = layers * sL
        nyR = max(1, int(round(Ly / (sL * (rl / rr) ** (1.0 / dim)))))
        syR = Ly / nyR
        m = rl * sL ** dim
        sxR = m / (rr * syR ** (dim - 1))
    smax = max_signal_speed(left, right, gamma, t_end)
    sol = exact_riemann(left, right, gamma)
    if t_start is None:
        coarse = sL if masses == "volume" else max(sL, sxR)
        t_start = 0.0 if smooth > 0 else startup_time(sol, coarse, smax, t_end)
    # fluid lattice beyond [0, 1]: farther than any wave travels by t_end; then a frozen buffer
    # (tag 3) at least 2.5 kernel supports wide stands for the rest of the infinite tube
    hL, hR = eta * sL, eta * sxR
    reach = 1.2 * t_end * smax
    extL_fluid, extR_fluid = reach + 4.0 * hL, reach + 4.0 * hR
    bufL, bufR = 5.0 * hL, 5.0 * hR
    extL, extR = extL_fluid + bufL, extR_fluid + bufR
    w = smooth * sL  # width of the tanh smoothing of the initial jump (0: sharp)

    t_start = float(t_start)
    if not (0.0 <= t_start < float(t_end)):
        raise WarpsphError(f"t_start = {t_start} must be >= 0 and below t_end = {t_end}")
    if t_start > 0 and smooth > 0:
        raise WarpsphError(f"smooth = {smooth} and t_start = {t_start}: choose one start-up (a smoothed jump at "
                           f"t = 0, or the exact solution at t_start)")

    def S(xs):
        if w <= 0:
            return np.where(xs < x0, 0.0, 1.0)
        return 0.5 * (1.0 + np.tanh((xs - x0) / w))

    def rho_of(xs):
        if t_start > 0:
            return sol.sample(xs, t_start, x0)[0]
        return rl + (rr - rl) * S(xs)

    # left block marches left from x0, right block right; each particle holds mass m (in 1D) or
    # m / s_y^(d-1) per unit length (in 2D/3D), so centres follow from the cumulative mass
    if masses not in ("equal", "volume"):
        raise WarpsphError(f"masses must be 'equal' or 'volume', got {masses!r}")
    if masses == "volume":
        # one lattice of spacing 1/nx on both sides (in 2D/3D `layers` rows across on both), masses
        # rho(x) dx^d: the start that volume-based adaptivity keeps (every particle near V_ref)
        sxR = sL
        if dim > 1:
            nyR, syR = layers, sL
        hR = eta * sL
        extR_fluid = reach + 4.0 * hR
        bufR = 5.0 * hR
        extR = extR_fluid + bufR
        xl = x0 - (np.arange(int(np.ceil((x0 + extL) / sL))) + 0.5) * sL
        xr = x0 + (np.arange(int(np.ceil((1.0 - x0 + extR) / sL))) + 0.5) * sL
    elif t_start > 0:
        # the exact solution at t_start: each gas marches outwards from the contact, where it meets
        # the other; every wave lies within smax t_start of x0
        xc = x0 + sol.u_star * t_start
        span = 2.0 * smax * t_start + 4.0 * max(sL, sxR)
        breaks = [x0 + sp * t_start for sp in sol.jump_speeds()]
        xl = _march(xc, -1, xc + extL, rho_of, m / (sL ** (dim - 1)), sL, 0.0, span=span, breaks=breaks)
        xr = _march(xc, +1, 1.0 - xc + extR, rho_of, m / (syR ** (dim - 1) if dim > 1 else 1.0), sxR, 0.0,
                    span=span, breaks=breaks)
    elif dim == 1 and w > 0:
        xl, xr = _march_1d(x0, extL, extR, rho_of, m, sL, sxR, w)
    else:
        xl = _march(x0, -1, x0 + extL, rho_of, m / (sL ** (dim - 1)), sL, w)
        xr = _march(x0, +1, 1.0 - x0 + extR, rho_of, m / (syR ** (dim - 1) if dim > 1 else 1.0), sxR, w)

    def cross(xs, n_side, s_side):
        if dim == 1:
            return xs[:, None]
        ys = (np.arange(n_side) + 0.5) * s_side
        if dim == 2:
            X, Y = np.meshgrid(xs, ys, indexing="ij")
            return np.column_stack([X.ravel(), Y.ravel()])
        X, Y, Z = np.meshgrid(xs, ys, ys, indexing="ij")
        return np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])

    nyL = layers if dim > 1 else 1
    XL = cross(xl, nyL, sL)
    XR = cross(xr, nyR, syR)
    x = np.vstack([XL, XR])
    n_l, n_r = len(XL), len(XR)
    if t_start > 0:
        rho, u, p = sol.sample(x[:, 0], t_start, x0)
    else:
        Sx = S(x[:, 0])
        rho = rl + (rr - rl) * Sx
        u = ul + (ur - ul) * Sx
        p = pl + (pr - pl) * Sx
    tag = np.where((x[:, 0] < -extL_fluid) | (x[:, 0] > 1.0 + extR_fluid), 3, 0).astype(np.int32)
    v = np.zeros((len(x), dim))
    v[:, 0] = u
    e = p / ((gamma - 1.0) * rho)
    mass = np.full(len(x), m) if masses == "equal" else rho * sL ** dim
    pad = 2.0 * max(sL, sxR)
    domain = [(float(x[:, 0].min() - pad), float(x[:, 0].max() + pad))]
    periodic = [False]
    for _ in range(dim - 1):
        domain.append((0.0, Ly))
        periodic.append(True)

    def exact(xs, t):
        r_, u_, p_ = sol.sample(np.asarray(xs)[..., 0] if np.ndim(xs) > 1 else xs, t, x0)
        return {"rho": r_, "u": u_, "p": p_}

    opts = SolverOptions(kernel=kernel, eta=float(eta), reconstruction=int(reconstruction))
    return Scene(name="shock_tube", dim=dim, domain=tuple(domain), periodic=tuple(periodic), gamma=float(gamma),
                 t_end=float(t_end), t_start=t_start, output_dt=float(output_dt) if output_dt else None,
                 view=((0.0, 1.0),) + tuple(domain[1:]),
                 particles={"x": x, "v": v, "m": mass, "rho": rho, "e": e, "p": p, "tag": tag},
                 options=opts, exact=exact, pressure_from_initial_density=True,
                 params={"eta": eta, "smooth": smooth, "masses": masses, "t_start": t_start},
                 notes=f"{n_l} left and {n_r} right particles; fluid extended by {extL_fluid:.3g} / {extR_fluid:.3g} "
                       f"past [0, 1], then frozen buffers {bufL:.3g} / {bufR:.3g} wide")
