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


def banded_channel(u=2.0, dx=0.05, L=1.0, H=0.4, eta=1.2, band=0.2):
    """The channel with its lower band (y < band) at half the spacing, fed so by a banded inlet layer."""
    from warpsph.bodies import banded_lattice, inlet_layer
    gamma = 1.4
    rho, p = 1.0, 1.0 / gamma
    e = p / ((gamma - 1) * rho)
    reach = SUPPORT * eta * dx * 1.15
    buffer = reach + 10 * dx
    lo, hi = (-buffer, 0.0), (-buffer + int(round((L + buffer) / dx)) * dx, H)
    x, spc = banded_lattice(lo, hi, dx, 2, 1, (0.0, band))
    template, tvol, tspc = inlet_layer(x, spc, lo[0] + 0.5 * dx, dx)
    n = len(x)
    v = np.zeros((n, 2))
    v[:, 0] = u
    tag = np.where(x[:, 0] < 0, 4, 0).astype(np.int32)
    inlet = Inlet(x=0.0, spacing=dx, template=template, rho=rho, v=(u, 0.0), e=e, h=eta * dx, buffer=buffer,
                  template_vol=tvol, template_h=eta * tspc)
    ob = OpenBoundaries(inlet=inlet, outlet_hi=(L, None), remove_after=2 * reach)
    P = {"x": x, "v": v, "m": rho * spc ** 2, "rho": np.full(n, rho), "e": np.full(n, e), "tag": tag,
         "h": eta * spc}
    return Scene(name="banded channel", dim=2, particles=P, domain=((-buffer - dx, L + 3 * reach), (0.0, H)),
                 periodic=(False, True), gamma=gamma, t_end=1.0, open=ob, options=SolverOptions(eta=eta))


def test_banded_inlet_layer_emits_both_lattices_without_gaps_or_overlaps():
    from warpsph.bodies import banded_lattice
    pts, spc = banded_lattice((0.0, 0.0), (1.0, 0.4), 0.05, 2, 1, (0.0, 0.2))
    assert np.isclose(np.sum(spc ** 2), 0.4)  # the cells tile the box
    assert np.sum(spc < 0.05) == 4 * 20 * 4
    sc = banded_channel()
    inl = sc.open.inlet
    assert sorted(np.unique(np.round(inl.template[:, 0], 6))) == [-0.0125, 0.0, 0.0125]
    s = Solver(sc, device="cpu")
    s.initialise()
    mass0 = None
    for t in (0.3, 0.6, 0.9):
        s.advance_to(t)
        d = s.particles.to_numpy()
        f = d["tag"] == 0
        assert len(np.unique(d["id"])) == s.particles.n
        mass = d["m"][f].sum()
        mass0 = mass0 or mass
        # the fluid's mass in [0, L] stays that of the box (within one inlet layer, 0.05 x 0.4 of it)
        assert abs(mass - 0.4) < 0.021, (t, mass)
        # every fine row carries particles dx / 2 apart and every coarse row dx apart: a layer emitted at
        # the wrong offset would leave a gap or a pair on top of each other. (The rows next to the band's
        # edges pair up as they go, a fine particle beside a coarse one pulled towards it, and in a band this
        # thin that reaches every row by x ~ 0.5: so the rows are checked where they are fresh from the inlet.)
        for fine, gap, (y0, y1) in ((True, 0.025, (0.05, 0.15)), (False, 0.05, (0.25, 0.35))):
            sel = f & ((d["m"] < 0.002) == fine) & (d["x"][:, 1] > y0) & (d["x"][:, 1] < y1) & (d["x"][:, 0] < 0.3)
            for y in np.unique(np.round(d["x"][sel, 1] / 0.0125)):
                row = np.sort(d["x"][sel & (np.round(d["x"][:, 1] / 0.0125) == y), 0])
                steps = np.diff(row)
                assert np.allclose(steps, gap, rtol=0.05), (t, fine, y, steps.min(), steps.max())
        # the inflow is carried through: the band's edges (static 2:1 spacing jumps) perturb single particles
        # by a few per cent, the mass-weighted mean stream not at all
        assert np.max(np.abs(d["v"][f, 0] - 2.0)) < 0.1
        assert abs(np.sum(d["m"][f] * d["v"][f, 0]) / mass - 2.0) < 2e-3


def test_banded_inlet_validation():
    sc = banded_channel()
    sc.open.inlet.template_vol = sc.open.inlet.template_vol[:-1]
    with pytest.raises(Exception, match="template_vol must hold"):
        sc.validate()
    sc = banded_channel()
    sc.open.inlet.template[0, 0] = -0.06
    with pytest.raises(Exception, match="offsets must span less than one spacing"):
        sc.validate()
