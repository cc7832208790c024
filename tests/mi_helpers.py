"""Set-ups for the MI1 derivative tests: periodic lattices carrying analytic fields."""
import numpy as np

from warpsph.scene import Scene, SolverOptions
from warpsph.solver import Solver


def lattice(dim, n, jitter=0.0, seed=0):
    dx = 1.0 / n
    axes = [(np.arange(n) + 0.5) * dx for _ in range(dim)]
    x = np.column_stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")])
    if jitter:
        rng = np.random.default_rng(seed)
        x = x + jitter * dx * rng.uniform(-1.0, 1.0, x.shape)
    return x, dx


def solver_with_fields(dim, n, vfun, efun, jitter=0.0, seed=0, kernel="cubic", order=2):
    """A periodic unit box; v and e given by functions of x (valid away from the seam at 0/1)."""
    x, dx = lattice(dim, n, jitter, seed)
    N = len(x)
    opts = SolverOptions(kernel=kernel, reconstruction=order, h_tol=1e-12, h_iterations=8)
    sc = Scene(name="fields", dim=dim, domain=tuple((0.0, 1.0) for _ in range(dim)), periodic=(True,) * dim,
               gamma=1.4, t_end=1.0,
               particles={"x": x, "v": vfun(x), "m": np.full(N, dx ** dim), "e": efun(x), "rho": np.ones(N)},
               options=opts)
    s = Solver(sc, device="cpu")
    s.initialise()
    return s, x, dx


def interior(x, margin):
    return np.all((x > margin) & (x < 1.0 - margin), axis=1)


def shuffle_particles(P, seed):
    """A scene's particle dict with ids 0..n-1 in the given order and then its rows shuffled (seed None: not
    shuffled): one process's answer given its particles in another order, matched by id."""
    n = len(P["m"])
    P["id"] = np.arange(n)
    if seed is not None:
        perm = np.random.default_rng(seed).permutation(n)
        for k in list(P):
            a = np.asarray(P[k])
            if a.ndim >= 1 and a.shape[0] == n:
                P[k] = a[perm]
    return P
