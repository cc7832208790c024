"""A small uniform box used by the tests (CLI errors, conservation, restart)."""
import numpy as np

from warpsph.scene import Scene, SolverOptions


def scene(n=8, dim=2, rho=1.0, p=1.0, mass_scale=1.0, gamma=1.4, shift=0.0, t_end=0.01, periodic=1,
          amplitude=0.0, output_dt=0.0, seed=1):
    n, dim = int(n), int(dim)
    dx = 1.0 / n
    axes = [(np.arange(n) + 0.5) * dx for _ in range(dim)]
    grid = np.meshgrid(*axes, indexing="ij")
    x = np.column_stack([g.ravel() for g in grid]) + shift
    N = len(x)
    rng = np.random.default_rng(int(seed))
    v = amplitude * rng.standard_normal((N, dim))
    m = np.full(N, rho * dx ** dim * mass_scale)
    e = np.full(N, p / ((gamma - 1.0) * rho)) if rho > 0 else np.full(N, 1.0)
    if rho <= 0:
        m = m * 0 + dx ** dim
    return Scene(name="box", dim=dim, domain=tuple((0.0, 1.0) for _ in range(dim)),
                 periodic=tuple(bool(periodic) for _ in range(dim)), gamma=gamma, t_end=t_end,
                 output_dt=output_dt or None,
                 particles={"x": x, "v": v, "m": m, "e": e, "rho": np.full(N, rho)},
                 options=SolverOptions())
