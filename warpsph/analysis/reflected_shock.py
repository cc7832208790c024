"""The shock reflected from a wall: its speed and the shocked state, against the exact reflection (numpy only)."""
import numpy as np

from warpsph.exact.shocks import reflected_shock


def reflected_shock_state(data, t, rho=1.0, u=1.0, p=1.0, gamma=1.4, wall=1.0):
    """Reflected shock of a snapshot: its speed (from where rho crosses the mid value between the
    incoming and the shocked density) and the mean rho and p over the middle half of the shocked gas.
    Returns (exact ReflectedShock, speed, rho, p)."""
    f = data["tag"] == 0
    x, r_, p_ = data["x"][f, 0], data["rho"][f], data["p"][f]
    ref = reflected_shock(rho, u, p, gamma)
    o = np.argsort(x)
    x, r_, p_ = x[o], r_[o], p_[o]
    mid = 0.5 * (rho + ref.rho)
    k = np.nonzero((r_[:-1] < mid) & (r_[1:] >= mid))[0][-1]
    xs = x[k] + (mid - r_[k]) / (r_[k + 1] - r_[k]) * (x[k + 1] - x[k])
    L = wall - xs
    sel = (x > xs + 0.25 * L) & (x < wall - 0.25 * L)
    return ref, (wall - xs) / t, r_[sel].mean(), p_[sel].mean()
