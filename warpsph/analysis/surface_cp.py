"""The surface pressure coefficient of a biconvex airfoil against shock-expansion theory (numpy only)."""
import math

import numpy as np

from warpsph.exact.shocks import biconvex_cp


def biconvex_surface_cp(data, walls, mach=2.0, thickness=0.1, alpha=0.0, gamma=1.4, bins=16):
    """Surface Cp: fluid particles within 1.5 local spacings of the airfoil, binned by the chord
    position of their nearest surface point over x/c in [0.1, 0.9], per surface. Returns the bin
    centres, the SPH and theory Cp for the upper and lower surfaces, and the largest deviation as a
    fraction of the largest |Cp| of the theory."""
    f = data["tag"] == 0
    x = data["x"][f]
    d, n = walls.query(x)
    spacing = np.sqrt(data["m"][f] / data["rho"][f])
    near = (d > 0) & (d < 1.5 * spacing)
    foot = x[near] - d[near, None] * n[near]
    a = math.radians(alpha)
    # chord coordinate in the airfoil's own frame
    xc = foot[:, 0] * math.cos(a) - foot[:, 1] * math.sin(a)
    upper = (n[near, 1] * math.cos(a) + n[near, 0] * math.sin(a)) > 0
    cp = (data["p"][f][near] - 1.0 / gamma) / (0.5 * mach * mach)
    edges = np.linspace(0.1, 0.9, bins + 1)
    mid = 0.5 * (edges[1:] + edges[:-1])
    th_u, th_l = biconvex_cp(mid, mach, thickness, alpha, gamma)
    out = {"x": mid, "theory_upper": th_u, "theory_lower": th_l}
    for side, mask in (("upper", upper), ("lower", ~upper)):
        vals = np.full(bins, np.nan)
        for k in range(bins):
            sel = mask & (xc >= edges[k]) & (xc < edges[k + 1])
            if np.any(sel):
                vals[k] = cp[sel].mean()
        out[side] = vals
    scale = max(np.max(np.abs(th_u)), np.max(np.abs(th_l)))
    dev = np.concatenate([out["upper"] - th_u, out["lower"] - th_l])
    out["max_error"] = float(np.nanmax(np.abs(dev)) / scale)
    out["mean_error"] = float(np.nanmean(np.abs(dev)) / scale)
    return out
