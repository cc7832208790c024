"""The double Mach reflection's fronts: the Mach stem's foot on the wall and the triple point (numpy only), and the
problem's states and incident shock line (Woodward & Colella 1984), which the scene's set-up uses too."""
import math

import numpy as np

PRE = (1.4, 0.0, 0.0, 1.0)
POST = (8.0, 8.25 * math.cos(math.pi / 6), -8.25 * math.sin(math.pi / 6), 116.5)
X0 = 1.0 / 6.0
INV_SQRT3 = 1.0 / math.sqrt(3.0)


def shock_x(y, t):
    """Position of the undisturbed incident shock on the line y at time t."""
    return X0 + (y + 20.0 * t) * INV_SQRT3


def dmr_fronts(data, t=0.2, ny=60):
    """Mach stem foot: the largest x on the wall (y < 2 dx) where p exceeds the mid-shock value 58.75;
    incident shock at the top (y > 1 - 2 dx); the triple point: along the front (the largest x with
    p > 58.75 per row of height dx), the lowest point where the front is within 1.5 dx of the
    undisturbed incident shock line."""
    dx = 1.0 / ny
    f = data["tag"] == 0
    x, y, p = data["x"][f, 0], data["x"][f, 1], data["p"][f]
    mid = 0.5 * (PRE[3] + POST[3])
    rows = np.arange(0.0, 1.0, dx)
    front = np.full(len(rows), np.nan)
    for k, y0 in enumerate(rows):
        sel = (y >= y0) & (y < y0 + dx) & (p > mid)
        if np.any(sel):
            front[k] = x[sel].max()
    yc = rows + 0.5 * dx
    stem = float(np.nanmax(front[yc < 2 * dx])) if np.any(np.isfinite(front[yc < 2 * dx])) else float("nan")
    on_line = np.abs(front - shock_x(yc, t)) < 1.5 * dx
    k = np.nonzero(on_line & (yc > 2 * dx))[0]
    triple = (float(front[k[0]]), float(yc[k[0]])) if k.size else (float("nan"), float("nan"))
    return {"mach_stem_x": stem, "triple_point": triple, "incident_top_x": float(shock_x(1.0, t))}
