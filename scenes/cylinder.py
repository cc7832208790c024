"""2D: a cylinder in a supersonic stream, started impulsively; a detached bow shock stands in front of it.

A circle of radius `radius` at the origin in a stream of Mach `mach` (rho = 1, p = 1/gamma, sound speed 1)
along +x, built by warpsph.setup.body_in_stream: a supersonic inlet `upstream` ahead of the body's front, an
outlet `downstream` behind its back, a periodic cross-stream of half-width `half_width` (0: the builder's
choices, 4, 4 and 5 radii, or wider where the row of cylinders would choke the stream behind its bow shocks:
7.5 radii at Mach 2, warpsph.setup.cascade_half_width). The whole domain starts as free stream, so the bow shock forms in front while
the gas leaves the rear faster than it can fill the space behind it (a near-vacuum wake forms there first).
With `adapt`, ds = dx / `refine` (2), split and merge by `adapt_measure` ("mass", the builder's default; or "volume"), within `body_distance` of the cylinder (0: the larger of 5 dx and twice
Billig's stand-off, `warpsph.setup.shock_layer_reach`) and at shocks; a strip about
the stagnation line enters refined (`refined_inlet`, on by default with an integer `refine`; see
warpsph.setup.body_in_stream). The ghosts lie in
layers parallel to the surface (`ghost_layout` "fitted"; "lattice" cuts them from a lattice), `ghost_refine`
times finer than the fluid next to the wall.
`measure(data, ...)` gives the bow shock's stand-off distance on the stagnation line against Billig's
correlation, Delta / R = 0.386 exp(4.67 / M^2), and the nose pressure against Rayleigh's pitot value
(warpsph.analysis.bow_shock). The bow shock settles late after the impulsive start, at about t = 2 at Mach 3
and 4.5 at Mach 2 (1.4 at Mach 4): measure after that (benchmarks/results/bow_shock.md, where an inviscid
finite-volume solution, benchmarks/fv_cylinder.py, stands 5-10 % above Billig's correlation at Mach 2-4).
"""
import math

from warpsph.analysis import bow_shock
from warpsph.bodies import circle
from warpsph.errors import WarpsphError
from warpsph.setup import body_in_stream


def scene(mach=3.0, radius=0.2, dx=0.02, t_end=2.0, upstream=0.0, downstream=0.0, half_width=0.0, adapt=False,
          body_distance=0.0, gamma=1.4, ghost_refine=2, ghost_layout="fitted", output_dt=0.0, refine=2.0,
          adapt_measure="mass", refined_inlet=None):
    radius, dx = float(radius), float(dx)
    if not radius > 0:
        raise WarpsphError(f"cylinder: radius = {radius!r} must be positive")
    body = circle((0.0, 0.0), radius, n=max(64, int(math.ceil(16 * math.pi * radius / max(dx, 1e-9)))), name="cylinder")
    return body_in_stream("cylinder", [body], mach, dx, t_end=t_end, upstream=upstream, downstream=downstream,
                          half_width=half_width, adapt=adapt, body_distance=body_distance, gamma=gamma,
                          ghost_refine=ghost_refine, ghost_layout=ghost_layout, output_dt=output_dt,
                          refine=refine, adapt_measure=adapt_measure, refined_inlet=refined_inlet)


def measure(data, mach=3.0, radius=0.2, gamma=1.4, **_):
    """The bow shock of a snapshot: stand-off distance on the stagnation line against Billig's correlation and
    nose pressure against Rayleigh's pitot value (warpsph.analysis.bow_shock)."""
    return bow_shock(data, mach, radius, gamma=gamma, body="cylinder")
