"""The bow shock of a blunt body (a cylinder in 2D, a sphere in 3D) in a stream along +x: its stand-off
distance on the stagnation line and the pressure at the nose, against Billig's correlation and Rayleigh's
pitot formula."""
import math

import numpy as np

from warpsph.exact.shocks import (billig_standoff, isentropic_p_ratio, normal_shock_p0_ratio, normal_shock_p_ratio,
                                  rayleigh_pitot)


def bow_shock(data, mach, radius, center=None, gamma=1.4, p_inf=None, body=None, rho_inf=1.0):
    """Stand-off and nose pressure of a snapshot (a dict of particle fields, as warpsph.io.load gives), in a
    stream of density rho_inf (1) and pressure p_inf (1 / gamma).

    The stand-off: along the stagnation line (fluid within 1.5 spacings of the axis through the body's
    centre), the pressure is averaged in bins of half a spacing from the inlet side towards the nose, and the
    shock sits where it first rises through the middle of the normal shock's jump, (p1 + p2) / 2; Delta is
    the distance from there to the nose. The nose pressure: fluid within 1.5 spacings of the surface and 20
    degrees of the stagnation line, fitted by p0 + c theta^2 (on a blunt nose p falls as cos^2 theta, so a
    plain mean over the window would read low); p0 is returned. The fitted pressure is each particle's isentropic
    stagnation pressure, p (1 + (gamma - 1) / 2 M^2)^(gamma / (gamma - 1)) at its own Mach number M (with the
    snapshot's velocities `v`): the gas next to the stagnation point still moves towards the wall, and its static
    pressure lies below the wall's by about rho u^2 / 2, which grows as the square of its distance from the wall
    (on the inviscid Mach 2 sphere 1.3 % at 0.0625 R, about four times the cylinder's: docs/decisions/nose-measure.md);
    the stagnation pressure of the stagnation streamline is the wall's. The static pressures' fit is returned as
    `nose_static`.
    The shock layer's entropy: the mean of p / rho^gamma over the stagnation line's fluid between the body and the
    shock, leaving out the shock's outer 30 % (its width), against the free stream's (`entropy`), beside the
    Rankine-Hugoniot jump of a normal shock (`entropy_exact`): in the inviscid flow the gas keeps that entropy from
    the shock to the nose, and any excess lowers the nose's pressure below pitot (at gamma = 1.4 an entropy 1 % high
    takes the stagnation pressure 2.5 % low).
    Returns a dict with the measured `standoff` (Delta / R), `standoff_exact` (Billig), their relative error
    `standoff_error`, `nose` (p0 / p_inf), `nose_exact` (pitot / p_inf), `nose_error`, `nose_static`, the spacings across
    the measured stand-off (`spacings`, in the free stream's particle spacing), `entropy` and `entropy_exact`."""
    x = np.asarray(data["x"], dtype=np.float64)
    dim = x.shape[1]
    body = body or ("cylinder" if dim == 2 else "sphere")
    c = np.zeros(dim) if center is None else np.asarray(center, dtype=np.float64)
    p_inf = 1.0 / gamma if p_inf is None else float(p_inf)
    f = np.asarray(data["tag"]) == 0
    x, p = x[f] - c, np.asarray(data["p"], dtype=np.float64)[f]
    spacing = (np.asarray(data["m"])[f] / np.asarray(data["rho"])[f]) ** (1.0 / dim)
    r = np.linalg.norm(x, axis=1)
    perp = np.linalg.norm(x[:, 1:], axis=1)
    p2 = normal_shock_p_ratio(mach, gamma) * p_inf
    p_mid = 0.5 * (p_inf + p2)
    # the free stream's spacing sets the bins and counts the spacings across the stand-off: the unshocked gas
    # ahead of the body (p below the shock's mid value), not the compressed layer behind the shock
    ahead = (x[:, 0] < -radius) & (perp < 3.0 * radius)
    free = ahead & (p < p_mid)
    ds = float(np.median(spacing[free])) if np.any(free) else (
        float(np.median(spacing[ahead])) if np.any(ahead) else float(np.median(spacing)))
    line = (x[:, 0] < -radius) & (perp < 1.5 * ds)
    standoff = math.nan
    x_shock = math.nan
    if np.count_nonzero(line) > 4:
        xs, ps = x[line, 0], p[line]
        w = 0.5 * ds
        edges = np.arange(xs.min(), -radius + w, w)
        k = np.clip(np.digitize(xs, edges) - 1, 0, len(edges) - 1)
        cnt = np.bincount(k, minlength=len(edges))
        tot = np.bincount(k, weights=ps, minlength=len(edges))
        have = cnt > 0
        centres = (edges + 0.5 * w)[have]
        prof = tot[have] / cnt[have]
        up = np.nonzero(prof >= p_mid)[0]
        if up.size and up[0] > 0:
            j = up[0]
            a = (p_mid - prof[j - 1]) / (prof[j] - prof[j - 1])
            x_shock = centres[j - 1] + a * (centres[j] - centres[j - 1])
            standoff = (-radius - x_shock) / radius
    nose = nose_static = math.nan
    rho = np.asarray(data["rho"], dtype=np.float64)[f]
    g = float(gamma)
    ang = np.arccos(np.clip(-x[:, 0] / np.maximum(r, 1e-300), -1.0, 1.0))
    sel = (r > radius) & (r - radius < 1.5 * spacing) & (ang < math.radians(20.0))
    if np.count_nonzero(sel) >= 3:
        A = np.column_stack([np.ones(np.count_nonzero(sel)), ang[sel] ** 2])
        nose_static = float(np.linalg.lstsq(A, p[sel], rcond=None)[0][0]) / p_inf
        pt = p[sel]
        if "v" in data:
            v2 = np.sum(np.asarray(data["v"], dtype=np.float64)[f][sel] ** 2, axis=1)
            pt = pt / isentropic_p_ratio(np.sqrt(rho[sel] * v2 / (g * np.maximum(pt, 1e-300))), g)
        nose = float(np.linalg.lstsq(A, pt, rcond=None)[0][0]) / p_inf
    k_inf = p_inf / float(rho_inf) ** g  # the free stream's p / rho^gamma
    # the shock's entropy jump, p2 / rho2^gamma over p1 / rho1^gamma = (p0_2 / p0_1)^-(gamma - 1)
    jump = normal_shock_p0_ratio(mach, gamma) ** (1.0 - g)
    entropy = math.nan
    if math.isfinite(x_shock):
        inner = line & (x[:, 0] > x_shock + 0.3 * (-radius - x_shock)) & (x[:, 0] < -radius)
        if np.count_nonzero(inner) >= 3:
            entropy = float(np.mean(p[inner] / rho[inner] ** g)) / k_inf
    s_ex = billig_standoff(mach, body)
    n_ex = rayleigh_pitot(mach, gamma)
    return {"standoff": standoff, "standoff_exact": s_ex, "standoff_error": standoff / s_ex - 1.0,
            "nose": nose, "nose_exact": n_ex, "nose_error": nose / n_ex - 1.0, "nose_static": nose_static,
            "spacings": standoff * radius / ds if math.isfinite(standoff) else math.nan,
            "entropy": entropy, "entropy_exact": jump}
