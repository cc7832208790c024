"""A test scene whose leapfrog fails at its start (tests/test_mpi.py, tests/test_bluff.py): a diamond at Mach 4
from the public API, whose sharp leading edge throws the first particle that meets it, with the time step's
velocity-change limit off (dv_cfl = 0; docs/decisions/velocity-change-limit.md). The default integrator redoes the
start with TVD-RK2; on several ranks every rank must do so together. `dv_cfl` set: the library's limit instead."""
from warpsph.bodies import Polygon
from warpsph.scene import SolverOptions
from warpsph.setup import body_in_stream


def scene(mach=4.0, dx=0.04, t_end=0.05, dv_cfl=0.0):
    s = 0.4
    body = Polygon([(-s, 0.0), (0.0, -0.25 * s), (s, 0.0), (0.0, 0.25 * s)], "diamond")
    return body_in_stream("diamond", [body], mach, dx, t_end=t_end, options=SolverOptions(dv_cfl=float(dv_cfl)))
