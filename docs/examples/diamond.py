"""A diamond (a double wedge) in a supersonic stream: a body-in-a-stream scene on the public API.

    warpsph run docs/examples/diamond.py --device cpu --out out/diamond
"""
import math

import numpy as np

from warpsph.bodies import Polygon
from warpsph.exact import theta_beta_mach
from warpsph.setup import body_in_stream


def scene(mach=2.5, chord=0.8, thickness=0.2, dx=0.02, t_end=1.0, adapt=False):
    """The diamond's corners on the x axis point into and out of the stream."""
    c, t = float(chord), float(thickness)
    body = Polygon([(-0.5 * c, 0.0), (0.0, -0.5 * t), (0.5 * c, 0.0), (0.0, 0.5 * t)], name="diamond")
    # inlet, outlet, periodic cross-stream, ghost layers, and with adapt the refinement next to the body
    # and at shocks: sized from the body and checked by the library
    return body_in_stream("diamond", [body], mach, dx, t_end=t_end, adapt=adapt)


def measure(data, mach=2.5, chord=0.8, thickness=0.2, gamma=1.4, **_):
    """Pressure on the two front faces (fluid within 1.5 spacings of them, from 40 to 85 % of their
    length) over the free stream's, against the attached oblique shock's p2 / p1."""
    theta = math.degrees(math.atan(thickness / chord))
    f = data["tag"] == 0
    x, y, p = data["x"][f, 0], np.abs(data["x"][f, 1]), data["p"][f]
    ux, uy = 0.5 * chord, 0.5 * thickness           # the upper front face runs from (-c/2, 0) by (ux, uy)
    L = math.hypot(ux, uy)
    s = ((x + 0.5 * chord) * ux + y * uy) / L       # along the face
    n = (-(x + 0.5 * chord) * uy + y * ux) / L      # out of it
    spacing = np.sqrt(data["m"][f] / data["rho"][f])
    sel = (s > 0.4 * L) & (s < 0.85 * L) & (n > 0) & (n < 1.5 * spacing)
    return {"p_face": float(np.mean(p[sel]) * gamma), "p_exact": theta_beta_mach(mach, theta, gamma).p_ratio}
