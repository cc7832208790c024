"""The attached oblique shock of a compression corner: its angle from the corner, the ramp's plateau pressure
and the shock's thickness, against the theta-beta-Mach relation (numpy only)."""
import math

import numpy as np

from warpsph.exact.shocks import theta_beta_mach


def ramp_shock(data, mach=2.5, angle=15.0, gamma=1.4, corner=0.5, ramp_length=1.0, dx=0.02):
    """Shock angle (degrees, from the corner) and ramp plateau pressure ratio p/p_inf of a snapshot
    (dict of particle fields). The angle comes from the p = (p1 + p2)/2 crossing along arcs of radius
    0.3 to 0.8 ramp lengths about the corner; the plateau is the mean over fluid particles within 3
    spacings of the ramp, between 20 % and 80 % of its length."""
    ref = theta_beta_mach(mach, angle, gamma)
    p_inf = 1.0 / gamma
    f = data["tag"] == 0
    x, y, p = data["x"][f, 0], data["x"][f, 1], data["p"][f]
    th = math.radians(angle)
    s = (x - corner) * math.cos(th) + y * math.sin(th)          # along the ramp
    nrm = -(x - corner) * math.sin(th) + y * math.cos(th)       # height above the ramp
    sel = (s > 0.2 * ramp_length) & (s < 0.8 * ramp_length) & (nrm > 0) & (nrm < 3.0 * dx) & (x > corner)
    plateau = float(np.mean(p[sel]) / p_inf) if np.any(sel) else float("nan")
    r = np.hypot(x - corner, y)
    phi = np.degrees(np.arctan2(y, x - corner))
    mid = 0.5 * (1.0 + ref.p_ratio) * p_inf
    angles = []
    for r0 in np.linspace(0.3, 0.8, 11) * ramp_length:
        band = (np.abs(r - r0) < 1.5 * dx) & (phi > angle + 2.0) & (phi < 89.0)
        if band.sum() < 10:
            continue
        ph, pp = phi[band], p[band]
        o = np.argsort(ph)
        ph, pp = ph[o], pp[o]
        # running mean over ~3 spacings of arc, then the last crossing from above (upstream at large phi)
        k = max(3, int(3.0 * dx / (r0 * math.radians(1.0)) / 4))
        sm = np.convolve(pp, np.ones(k) / k, mode="same")
        above = sm > mid
        idx = np.nonzero(above[:-1] & ~above[1:])[0]
        if idx.size:
            j = idx[-1]
            w = (sm[j] - mid) / (sm[j] - sm[j + 1])
            angles.append(ph[j] + w * (ph[j + 1] - ph[j]))
    beta = float(np.median(angles)) if angles else float("nan")
    return {"beta": beta, "beta_exact": ref.beta, "plateau": plateau, "plateau_exact": ref.p_ratio,
            "arcs": len(angles),
            "shock_width": shock_thickness(data, beta, mach, angle, gamma, corner, ramp_length, dx),
            "shock_width_far": shock_thickness(data, beta, mach, angle, gamma, corner, ramp_length, dx, (0.4, 0.8))}


def shock_thickness(data, beta, mach=2.5, angle=15.0, gamma=1.4, corner=0.5, ramp_length=1.0, dx=0.02, span=(0.1, 0.4)):
    """The shock's thickness: across the line from the corner at the measured angle beta, over `span`
    (fractions of the ramp length along it), the pressure binned in dx / 4 (fraction of the theory's
    jump) and the thickness 1 / max slope, the slope taken over two bins. Robust to the small bumps
    ahead of the shock that a 10-90 % rise distance picks up. nan with too few bins."""
    if not np.isfinite(beta):
        return float("nan")
    ref = theta_beta_mach(mach, angle, gamma)
    p1 = 1.0 / gamma
    f = data["tag"] == 0
    x, y, p = data["x"][f, 0] - corner, data["x"][f, 1], data["p"][f]
    b = math.radians(beta)
    along = x * math.cos(b) + y * math.sin(b)
    across = -x * math.sin(b) + y * math.cos(b)  # > 0 upstream of the shock
    sel = (along > span[0] * ramp_length) & (along < span[1] * ramp_length) & (np.abs(across) < 10 * dx)
    w = 0.25 * dx
    edges = np.arange(-10 * dx, 10 * dx + 1e-12, w)
    nb = len(edges) - 1
    k = np.clip(np.digitize(across[sel], edges) - 1, 0, nb - 1)
    cnt = np.bincount(k, minlength=nb)
    tot = np.bincount(k, weights=p[sel], minlength=nb)
    if np.count_nonzero(cnt) < 8:
        return float("nan")
    prof = np.full(nb, np.nan)
    prof[cnt > 0] = (tot[cnt > 0] / cnt[cnt > 0] - p1) / ((ref.p_ratio - 1.0) * p1)
    slope = np.abs(prof[2:] - prof[:-2]) / (2 * w)
    return float(1.0 / np.nanmax(slope)) if np.any(np.isfinite(slope)) else float("nan")
