"""PySPH 1.0b2 MAGMA2 on a warpsph shock-tube set-up (run in PySPH's own venv: benchmarks/peers/README.md).

  python benchmarks/peers/pysph_tube.py SETUP.npz RESULT.json

SETUP.npz is written by `benchmarks/riemann_startup.py` from the warpsph scene: the particles' x, m, u and
intended rho, p (all of them, frozen buffers included: here they are ordinary fluid between mirror ends, which
cannot reach [0.1, 0.9] by t_end because the lattice runs on past it farther than any wave travels), the
start and end times, gamma and the Riemann states. The scheme is the one of PySPH's own
examples/gas_dynamics/sod_shocktube.py: MAGMA2Scheme(dim=1, ndes=7), other options at their defaults
(WendlandQuinticC6, TVD-RK2 with recycled accelerations), with a fixed dt of 1e-4 scaled by Sod's largest
signal speed over this problem's. e = p / ((gamma - 1) rho) from the intended state, as PySPH's set-up does.
The result is the particle-mean L1 error of rho, u, p over [0.1, 0.9] against the exact solution, the norm
benchmarks/common.py:tube_errors uses.
"""
import importlib.util
import json
import os
import sys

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


class Tube(Application):
    def __init__(self, setup, **kw):
        self.tube = setup
        super().__init__(**kw)

    def create_particles(self):
        s = self.tube
        x, m, rho, u, p = (np.asarray(s[k], dtype=np.float64) for k in ("x", "m", "rho", "u", "p"))
        g = float(s["gamma"])
        h = 1.2 * m / rho  # hdx = 1.2 of the local spacing, as PySPH's shock-tube set-up
        f = gpa(name="fluid", x=x, m=m, rho=rho, u=u, p=p, e=p / ((g - 1.0) * rho), h=h, h0=h.copy(),
                wij=np.ones_like(x))
        self.scheme.setup_properties([f])
        return [f]

    def create_domain(self):
        # mirror ends one half spacing past the end particles, as PySPH's shock-tube examples
        x, m, rho = (np.asarray(self.tube[k], dtype=np.float64) for k in ("x", "m", "rho"))
        lo, hi = np.argmin(x), np.argmax(x)
        return DomainManager(xmin=x[lo] - 0.5 * m[lo] / rho[lo], xmax=x[hi] + 0.5 * m[hi] / rho[hi], mirror_in_x=True,
                             n_layers=2)

    def create_scheme(self):
        return MAGMA2Scheme(fluids=["fluid"], solids=[], dim=1, gamma=float(self.tube["gamma"]), has_ghosts=True,
                            ndes=7)

    def configure_scheme(self):
        s = self.tube
        smax = float(s["smax"])
        self.scheme.configure_solver(tf=float(s["t_end"]) - float(s["t_start"]), dt=1e-4 * SOD_SMAX / max(smax, SOD_SMAX),
                                     pfreq=10 ** 9)


def main(argv):
    setup = dict(np.load(argv[0]))
    out = argv[1]
    work = out + ".pysph"
    app = Tube(setup, fname="tube", output_dir=work)
    app.run(["--disable-output", "-q", "-d", work])
    f = app.particles[0]
    t = float(setup["t_end"])
    x = f.x.copy()
    sel = (x > 0.1) & (x < 0.9)
    sol = riemann.exact_riemann(setup["left"], setup["right"], float(setup["gamma"]))
    r_, u_, p_ = sol.sample(x[sel], t, float(setup["x0"]))
    res = {"rho": float(np.mean(np.abs(f.rho[sel] - r_))), "u": float(np.mean(np.abs(f.u[sel] - u_))),
           "p": float(np.mean(np.abs(f.p[sel] - p_))), "N": int(len(x)), "t": t}
    with open(out, "w") as fh:
        json.dump(res, fh)
    print(json.dumps(res))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
