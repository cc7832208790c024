"""Open boundaries: a supersonic inlet and an outlet keep a uniform stream uniform, with a steady
particle count, unique ids and compaction that loses nothing else."""
import numpy as np
import pytest

from warpsph.boundaries import Inlet, OpenBoundaries
from warpsph.kernels.common import SUPPORT
from warpsph.scene import Scene, SolverOptions
from warpsph.solver import Solver


def channel(u=2.0, dx=0.05, L=1.0, H=0.4, eta=1.2):
    gamma = 1.4
    rho, p = 1.0, 1.0 / gamma
    e = p / ((gamma - 1) * rho)
    reach = SUPPORT * eta * dx * 1.15
    buffer = reach + 10 * dx
    ny = int(round(H / dx))
    xs = -buffer + (np.arange(int(round((L + buffer) / dx))) + 0.5) * dx
    ys = (np.arange(ny) + 0.5) * dx
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    x = np.column_stack([X.ravel(), Y.ravel()])
    n = len(x)
    v = np.zeros((n, 2))
    v[:, 0] = u
    tag = np.where(x[:, 0] < 0, 4, 0).astype(np.int32)
    inlet = Inlet(x=0.0, spacing=dx, template=np.column_stack([np.zeros(ny), ys]), rho=rho, v=(u, 0.0), e=e,
                  h=eta * dx, buffer=buffer)
    ob = OpenBoundaries(inlet=inlet, outlet_hi=(L, None), remove_after=2 * reach)
    P = {"x": x, "v": v, "m": np.full(n, rho * dx * dx), "rho": np.full(n, rho), "e": np.full(n, e), "tag": tag,
         "h": np.full(n, eta * dx)}
    return Scene(name="channel", dim=2, particles=P, domain=((-buffer - dx, L + 3 * reach), (0.0, H)),
                 periodic=(False, True), gamma=gamma, t_end=1.0, open=ob, options=SolverOptions(eta=eta))


@pytest.mark.parametrize("integrator", ["rk2", "kdk"])
def test_uniform_stream_through_inlet_and_outlet(integrator):
    sc = channel()
    sc.options.update(integrator=integrator)
    s = Solver(sc, device="cpu")
    s.initialise()
    counts = []
    for t in np.linspace(0.25, 1.0, 4):
        s.advance_to(t)
        d = s.particles.to_numpy()
        counts.append(int(np.sum(d["tag"] == 0)))
        assert len(np.unique(d["id"])) == s.particles.n  # ids unique
    f = d["tag"] == 0
    # fluid fills [0, L] and nothing else
    assert d["x"][f, 0].min() >= 0.0 and d["x"][f, 0].max() <= 1.0
    # two flow-throughs: everything that started inside has left, the inlet kept feeding
    assert s.stats["inflow"] > 1.5 * counts[0] and s.stats["outflow"] > 1.5 * counts[0]
    # the particle count is steady (within one inlet layer of 8 particles)
    assert max(counts) - min(counts) <= 8, counts
    # the stream stays uniform
    assert np.max(np.abs(d["rho"][f] - 1.0)) < 2e-3
    assert np.max(np.abs(d["v"][f, 0] - 2.0)) < 2e-3
    assert np.max(np.abs(d["v"][f, 1])) < 2e-3
    assert np.max(np.abs(d["p"][f] * 1.4 - 1.0)) < 5e-3


def test_inlet_validation():
    sc = channel()
    sc.open.inlet.v = (-1.0, 0.0)
    with pytest.raises(Exception, match="flow towards \\+x"):
        sc.validate()
    sc = channel()
    sc.open.remove_after = 0.0
    with pytest.raises(Exception, match="positive removal distance"):
        sc.validate()
