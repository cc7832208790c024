"""A test scene whose leapfrog fails at its start (tests/test_mpi.py): a diamond at Mach 4 from the public API,
whose sharp leading edge throws the first particle that meets it (benchmarks/results/bluff.md). The default
integrator redoes the start with TVD-RK2; on several ranks every rank must do so together."""
from warpsph.bodies import Polygon
from warpsph.setup import body_in_stream


def scene(mach=4.0, dx=0.04, t_end=0.05):
    s = 0.4
    body = Polygon([(-s, 0.0), (0.0, -0.25 * s), (s, 0.0), (0.0, 0.25 * s)], "diamond")
    return body_in_stream("diamond", [body], mach, dx, t_end=t_end)
