"""A contact carried along a periodic box (a test scene for runs on several ranks): the dense half moves
from one rank's cells into the other's, so the decomposition must be cut afresh on the way. The stream is
along y, the axis the Morton curve's first cut halves. With `adapt` the dense half's particles merge (its spacing is
ds_min, the target there is ds_max) and a refine box in the light half splits those that enter it: particles are
made and removed on every rank, next to and across the ranks' borders."""
import numpy as np

from warpsph.scene import Scene, SolverOptions


def scene(n=16, u=2.0, t_end=0.2, adapt=False):
    d = 1.0 / (2 * int(n))  # the light half's spacing; the dense half's is d / 2 (four times the density)
    parts = []
    for y0, y1, dx, rho in ((0.0, 0.5, 0.5 * d, 4.0), (0.5, 1.0, d, 1.0)):
        gx = np.arange(0.5 * dx, 0.25, dx)
        gy = np.arange(y0 + 0.5 * dx, y1, dx)
        X, Y = np.meshgrid(gx, gy, indexing="ij")
        x = np.column_stack([X.ravel(), Y.ravel()])
        parts.append((x, np.full(len(x), rho * dx * dx), np.full(len(x), rho)))
    x = np.concatenate([q[0] for q in parts])
    m = np.concatenate([q[1] for q in parts])
    rho = np.concatenate([q[2] for q in parts])
    gamma = 1.4
    v = np.zeros_like(x)
    v[:, 1] = u
    P = {"x": x, "v": v, "m": m, "rho": rho, "e": 1.0 / ((gamma - 1.0) * rho)}
    opts = SolverOptions(precision="float64")
    if adapt:
        opts.update(adapt=True, ds_max=d, ds_min=0.5 * d, refine_boxes=(((0.0, 0.6), (0.25, 0.8)),), adapt_every=5)
    return Scene(name="contact", dim=2, particles=P, domain=((0.0, 0.25), (0.0, 1.0)), periodic=(True, True),
                 gamma=gamma, t_end=t_end, options=opts)
