"""PySPH 1.0b2 MAGMA2 on a warpsph set-up (run in PySPH's own venv: benchmarks/peers/README.md).

  python benchmarks/peers/pysph_run.py SETUP.npz RESULT.json [--openmp]

SETUP.npz is written from a warpsph scene by `benchmarks/riemann_startup.py` or `benchmarks/pareto.py`: the
particles' positions, masses, velocities and intended rho, p, gamma, the start and end times, and `kind`:

- `tube` (1D, the default when `kind` is absent): all particles, frozen buffers included (here they are
  ordinary fluid between mirror ends, which cannot reach [0.1, 0.9] by t_end because the lattice runs on past
  it farther than any wave travels). The scheme is the one of PySPH's own
  examples/gas_dynamics/sod_shocktube.py: MAGMA2Scheme(dim=1, ndes=7), other options at their defaults
  (WendlandQuinticC6, TVD-RK2 with recycled accelerations), h = 1.2 of the local spacing, a fixed dt: the
  set-up's `dt` where it has one, else 1e-4 scaled by Sod's largest signal speed over this problem's.
- `blast` (2D): the particles of a free disc (Sedov). The scheme is the one of PySPH's
  examples/gas_dynamics/sedov.py: MAGMA2Scheme(dim=2, ndes=40), h = 1.2 (m / rho)^(1/2); the set-up's
  `reconstruction` order (that example uses 0 on its own initial condition); the time step is MAGMA2's own
  adaptive one (0.2 of its force and Courant limits) from the set-up's `dt` (a fixed dt cannot follow a blast
  whose centre starts a million times hotter than the gas).

e = p / ((gamma - 1) rho) from the intended state, as PySPH's set-ups do. RESULT.json gets the particle count,
the steps, the solver's wall time (`solve`, without the set-up and the equations' compilation, which PySPH
caches) and, for tubes, the particle-mean L1 errors of rho, u, p over [0.1, 0.9] against the exact solution
(the norm of benchmarks/common.py:tube_errors). The final particles go to RESULT.npz (x as an N x dim array, v,
rho, p, m), so the caller measures them with its own functions.
"""
import importlib.util
import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
_spec = importlib.util.spec_from_file_location("riemann", os.path.join(HERE, "..", "..", "warpsph", "exact", "riemann.py"))
riemann = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(riemann)

from pysph.base.nnps import DomainManager  # noqa: E402
from pysph.base.utils import get_particle_array as gpa  # noqa: E402
from pysph.solver.application import Application  # noqa: E402
from pysph.sph.gas_dynamics.magma2 import MAGMA2Scheme  # noqa: E402

SOD_SMAX = 2.19  # largest |u| + c of Sod's exact solution
HFACT = 1.2      # h over the local spacing, as PySPH's gas-dynamics examples


class Case(Application):
    def __init__(self, setup, **kw):
        self.case = setup
        self.kind = str(setup["kind"]) if "kind" in setup else "tube"
        self.dim = 1 if self.kind == "tube" else 2
        super().__init__(**kw)

    def create_particles(self):
        s = self.case
        x = np.asarray(s["x"], dtype=np.float64).reshape(len(s["m"]), -1)
        m, rho, p = (np.asarray(s[k], dtype=np.float64) for k in ("m", "rho", "p"))
        v = np.asarray(s["v"] if "v" in s else s["u"], dtype=np.float64).reshape(len(m), -1)
        g = float(s["gamma"])
        h = HFACT * (m / rho) ** (1.0 / self.dim)
        cols = {"x": x[:, 0], "u": v[:, 0]}
        if self.dim == 2:
            cols.update(y=x[:, 1], v=v[:, 1])
        f = gpa(name="fluid", m=m, rho=rho, p=p, e=p / ((g - 1.0) * rho), h=h, h0=h.copy(), wij=np.ones_like(m),
                **cols)
        self.scheme.setup_properties([f])
        return [f]

    def create_domain(self):
        if self.kind != "tube":
            return None
        # mirror ends one half spacing past the end particles, as PySPH's shock-tube examples
        x, m, rho = (np.asarray(self.case[k], dtype=np.float64).ravel() for k in ("x", "m", "rho"))
        lo, hi = np.argmin(x), np.argmax(x)
        return DomainManager(xmin=x[lo] - 0.5 * m[lo] / rho[lo], xmax=x[hi] + 0.5 * m[hi] / rho[hi], mirror_in_x=True,
                             n_layers=2)

    def create_scheme(self):
        g = float(self.case["gamma"])
        if self.kind == "tube":
            return MAGMA2Scheme(fluids=["fluid"], solids=[], dim=1, gamma=g, has_ghosts=True, ndes=7)
        return MAGMA2Scheme(fluids=["fluid"], solids=[], dim=2, gamma=g, ndes=40,
                            reconstruction_order=int(self.case["reconstruction"]))

    def configure_scheme(self):
        s = self.case
        tf = float(s["t_end"]) - float(s["t_start"])
        if self.kind == "tube":
            dt = float(s["dt"]) if "dt" in s else 1e-4 * SOD_SMAX / max(float(s["smax"]), SOD_SMAX)
            self.scheme.configure_solver(tf=tf, dt=dt, pfreq=10 ** 9)
        else:
            self.scheme.configure_solver(tf=tf, dt=float(s["dt"]), adaptive_timestep=True, pfreq=10 ** 9)


def main(argv):
    setup = dict(np.load(argv[0]))
    out = argv[1]
    work = out + ".pysph"
    app = Case(setup, fname="case", output_dir=work)
    app.setup(["--disable-output", "-q", "-d", work] + (["--openmp"] if "--openmp" in argv[2:] else []))
    t0 = time.perf_counter()
    app.solve()
    wall = time.perf_counter() - t0
    f = app.particles[0]
    t = float(setup["t_end"])
    X = np.column_stack([f.x, f.y][:app.dim]) if app.dim == 2 else f.x.copy()[:, None]
    V = np.column_stack([f.u, f.v][:app.dim]) if app.dim == 2 else f.u.copy()[:, None]
    res = {"N": int(len(f.x)), "t": t, "steps": int(app.solver.count), "wall": wall,
           "finite": bool(np.all(np.isfinite(f.rho)) and np.all(np.isfinite(f.p)))}
    if app.kind == "tube":
        x = X[:, 0]
        sel = (x > 0.1) & (x < 0.9)
        sol = riemann.exact_riemann(setup["left"], setup["right"], float(setup["gamma"]))
        r_, u_, p_ = sol.sample(x[sel], t, float(setup["x0"]))
        res.update(rho=float(np.mean(np.abs(f.rho[sel] - r_))), u=float(np.mean(np.abs(f.u[sel] - u_))),
                   p=float(np.mean(np.abs(f.p[sel] - p_))))
    np.savez(os.path.splitext(out)[0] + ".npz", x=X, v=V, rho=f.rho.copy(), p=f.p.copy(), m=f.m.copy())
    with open(out, "w") as fh:
        json.dump(res, fh)
    print(json.dumps(res))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
