"""The builders the wall scenes share (warpsph.setup): the ghost recipe, the refined inlet, a body in a stream."""
import math
import os

import numpy as np
import pytest

from tests.conftest import SCENES
from warpsph.bodies import Polygon, Walls, banded_lattice, circle, ghost_depth
from warpsph.errors import WarpsphError
from warpsph.run import build_scene
from warpsph.scene import SolverOptions
from warpsph.setup import body_in_stream, lattice_inlet, wall_ghosts


@pytest.mark.parametrize("layout", ["fitted", "lattice"])
def test_wall_ghosts_fill_the_layer_under_the_surface(layout):
    """The ghosts' volumes add up to the layer they stand for (an annulus of the ghost depth inside the circle), every
    ghost lies inside the body within that depth, and their h starts at the wall fluid's (eta * fluid_spacing)."""
    R, dx = 0.2, 0.02
    walls = Walls([circle((0.0, 0.0), R, n=256)], 2)
    eta = 1.2
    depth = ghost_depth(dx, eta)
    g = wall_ghosts(walls, dx / 2, depth, 1.0, 2.5, eta, dx, layout)
    # fitted: whole layers, ceil(depth / spacing) of them; lattice: the points within the depth
    L = math.ceil(depth / (dx / 2)) * dx / 2 if layout == "fitted" else depth
    area = math.pi * (R ** 2 - (R - L) ** 2)
    assert abs(g["vol"].sum() / area - 1.0) < 0.03, g["vol"].sum() / area
    r = np.linalg.norm(g["x"], axis=1)
    assert np.all(r < R) and np.all(r > R - L - 1e-12)
    assert np.allclose(g["h"], eta * dx) and np.all(g["tag"] == 1)
    assert np.allclose(g["m"], g["vol"]) and np.allclose(g["e"], 2.5)


def test_wall_ghosts_box_keeps_only_the_faces_the_fluid_touches():
    """With a box, fitted layers keep the ghosts whose foot on the surface lies in it: a slab's top face only."""
    slab = Polygon([(-1.0, -1.0), (1.0, -1.0), (1.0, 0.0), (-1.0, 0.0)], "slab")
    walls = Walls([slab], 2)
    depth = ghost_depth(0.04, 1.2)
    every = wall_ghosts(walls, 0.02, depth, 1.0, 1.0, 1.2, 0.04, "fitted")
    top = wall_ghosts(walls, 0.02, depth, 1.0, 1.0, 1.2, 0.04, "fitted", ((-0.5, -0.5 * depth), (0.5, 0.5 * depth)))
    foot = top["x"] + top["wd"][:, None] * top["wn"]  # wd is minus the (negative) distance: the foot on the surface
    assert len(top["x"]) < 0.3 * len(every["x"])
    assert np.all(np.abs(foot[:, 1]) < 1e-9) and np.all(np.abs(foot[:, 0]) < 0.5)
    # the kept layer is whole: its volume is the box's stretch of the layer
    assert abs(top["vol"].sum() / (1.0 * math.ceil(depth / 0.02) * 0.02) - 1.0) < 0.05


def test_lattice_inlet_is_the_first_column_of_a_banded_lattice():
    """The inlet's layer is the lattice's first column of cells: its fine rows where the band is, their volumes adding
    up to the column's area, kept rows within `keep`."""
    dx, refine = 0.04, 2
    lo, hi = (-0.2, -0.4), (0.6, 0.4)
    pts, spc = banded_lattice(lo, hi, dx, refine, 1, (-0.12, 0.12))
    inlet = lattice_inlet(pts, spc, lo[0], dx, 0.0, 1.0, (2.0, 0.0), 1.5, 1.2, 0.2)
    t = np.asarray(inlet.template)
    assert np.all(np.abs(t[:, 0]) < 0.5 * dx)
    assert abs(inlet.volumes(2).sum() - dx * (hi[1] - lo[1])) < 1e-12
    fine = inlet.volumes(2) < 0.5 * dx * dx
    assert np.all(np.abs(t[fine, 1]) < 0.12) and np.all(np.abs(t[~fine, 1]) > 0.12)
    assert np.allclose(inlet.lengths()[fine], 1.2 * dx / refine) and np.allclose(inlet.lengths()[~fine], 1.2 * dx)
    kept = lattice_inlet(pts, spc, lo[0], dx, 0.0, 1.0, (2.0, 0.0), 1.5, 1.2, 0.2, keep=(0.0, 0.4))
    assert np.all(np.asarray(kept.template)[:, 1] > 0) and len(kept.template) < len(t)


def test_body_in_stream_refined_inlet_strip_covers_the_body_across_the_stream():
    """refined_inlet (on by default with adapt and an integer refine): a strip as wide as the body across the
    stream and the refined band beyond it enters at ds_min and a refine box keeps it so up to the body's front
    (the airfoil's and the corner's rule, for any body), at every dx (a strip about the leading point only, 5 dx
    and the grading wide, was narrower than the cylinder at dx = 0.032 and left its shock's subsonic part to a
    split front: stand-off +5.4 % against +3.5 %, docs/decisions/refined-inlet.md); off by default with a
    non-integer refine; asked for with one, refused with the value named."""
    from warpsph.setup import inlet_band
    R, y0 = 0.2, 0.1
    for dx in (0.04, 0.02):
        c = circle((0.0, y0), R, n=128)
        sc = body_in_stream("c", [c], 3.0, dx, adapt=True)
        (blo, bhi), = sc.options.boxes(2)
        yb = inlet_band("c", dx, 2.0, sc.options.body_distance, sc.options)
        assert yb >= sc.options.body_distance
        assert abs(bhi[0] + R) < 1e-12
        assert y0 - R - yb - dx - 1e-9 <= blo[1] <= y0 - R - yb + 1e-9, (dx, blo, yb)
        assert y0 + R + yb - 1e-9 <= bhi[1] <= y0 + R + yb + dx + 1e-9, (dx, bhi, yb)
    dx = 0.04
    c = circle((0.0, 0.0), R, n=128)
    sc = body_in_stream("c", [c], 3.0, dx, adapt=True)
    (lo, hi), = sc.options.boxes(2)
    assert abs(hi[0] + R) < 1e-12 and abs(lo[1] + hi[1]) < 1e-12 and hi[1] > R
    tmpl, vol = np.asarray(sc.open.inlet.template), sc.open.inlet.volumes(2)
    fine = vol < 0.5 * dx * dx
    rows = np.unique(np.round(tmpl[fine, 1], 9))
    assert np.all(np.abs(rows) < hi[1]) and len(rows) == int(round(2 * hi[1] / (dx / 2)))
    x, m, tag = (np.asarray(sc.particles[k]) for k in ("x", "m", "tag"))
    ahead = (tag != 1) & (x[:, 0] < -R - 0.1) & (np.abs(x[:, 1]) < hi[1] - dx)
    assert ahead.sum() > 20 and np.allclose(m[ahead], dx * dx / 4)
    for plain in (body_in_stream("c", [c], 3.0, dx, adapt=True, refined_inlet=False),
                  body_in_stream("c", [c], 3.0, dx, adapt=True, refine=2.5)):
        assert not plain.options.refine_boxes and np.allclose(plain.open.inlet.volumes(2), dx * dx)
    with pytest.raises(WarpsphError, match="refined_inlet needs an integer refine, got 2.5"):
        body_in_stream("c", [c], 3.0, dx, adapt=True, refined_inlet=True, refine=2.5)
    from warpsph.bodies import sphere
    ball = sphere((0.0, 0.0, 0.0), 0.1, 2)
    assert not body_in_stream("s", [ball], 2.0, 0.025, adapt=True, half_width=0.25).options.refine_boxes  # 3D: off
    with pytest.raises(WarpsphError, match="refined_inlet is built for 2D streams"):
        body_in_stream("s", [ball], 2.0, 0.025, adapt=True, half_width=0.25, refined_inlet=True)


def test_body_in_stream_adaptive_ghost_layer_is_as_deep_as_the_wall_fluid_reaches():
    """With adapt, the fluid at the wall is ds_min fine (body_distance keeps coarser fluid away), so the ghost layer
    is as deep as a ds_min particle's support, not a coarse one's; a refined zone too narrow to keep the coarse
    support off the wall keeps the coarse depth. The default builder splits and merges by mass."""
    from warpsph.ghosts import ghost_depth
    dx, R = 0.04, 0.2
    c = circle((0.0, 0.0), R, n=128)

    def deepest(sc):
        x, tag = np.asarray(sc.particles["x"]), np.asarray(sc.particles["tag"])
        return R - np.linalg.norm(x[tag == 1], axis=1).min()

    eta = SolverOptions().eta
    fine, coarse = ghost_depth(dx / 2, eta), ghost_depth(dx, eta)
    sc = body_in_stream("c", [c], 3.0, dx, adapt=True)
    assert sc.options.adapt_measure == "mass"
    from warpsph.run import build_scene, resolve_scene
    cyl = build_scene(resolve_scene("cylinder"), {"adapt": True, "dx": dx})  # the scene takes the builder's rules
    assert cyl.options.adapt_measure == "mass" and cyl.options.refine_boxes
    g = dx / 4  # the ghosts' spacing: the deepest layer lies within one of the depth
    assert fine - g < deepest(sc) <= fine + g
    narrow = body_in_stream("c", [c], 3.0, dx, adapt=True, body_distance=0.5 * coarse)
    assert coarse - g < deepest(narrow) <= coarse + g
    assert coarse - 2 * g < deepest(body_in_stream("c", [c], 3.0, dx)) <= coarse + 2 * g


def test_body_in_stream_periodic_image_and_ghost_spacing_checks():
    """Across the periodic edges a body meets its image: a half_width that leaves the two a kernel support apart is
    accepted even where the body sits nearer than that to the edge. ghost_spacing sets the ghosts' spacing."""
    c = circle((0.0, 0.0), 0.2, n=64)
    sc = body_in_stream("c", [c], 3.0, 0.02, half_width=0.25)
    assert sc.domain[1] == (-0.25, 0.25)
    with pytest.raises(WarpsphError, match="from its periodic image"):
        body_in_stream("c", [c], 3.0, 0.02, half_width=0.22)
    with pytest.raises(WarpsphError, match="ghost_spacing = -1.0 must be a spacing >= 0"):
        body_in_stream("c", [c], 3.0, 0.02, ghost_spacing=-1.0)
    coarse = body_in_stream("c", [c], 3.0, 0.02, ghost_spacing=0.02, options=SolverOptions())
    fine = body_in_stream("c", [c], 3.0, 0.02)
    ng = lambda s: int(np.count_nonzero(np.asarray(s.particles["tag"]) == 1))  # noqa: E731
    assert 3.0 < ng(fine) / ng(coarse) < 5.0  # half the spacing in 2D: about four times the ghosts


def test_sphere3d_is_a_body_in_a_stream():
    """The sphere scene is body_in_stream (its ghosts: tests/test_scenes_bodies.py): its inlet, outlet and
    cross-section stand where its parameters put them."""
    sc = build_scene(os.path.join(SCENES, "sphere3d.py"), {"dx": 0.05})
    assert abs(sc.open.inlet.x + 0.3) < 1e-12 and abs(sc.open.outlet_hi[0] - 0.4) < 1e-12
    assert sc.domain[1] == (-0.25, 0.25) and sc.periodic == (False, True, True)


def test_body_in_stream_warns_of_ghosts_coarser_than_half_the_wall_fluid(capsys):
    """Ghosts coarser than half the wall fluid's spacing (a ghost_spacing given, or ghost_refine 1) are warned of,
    naming both spacings; the default spacing is not."""
    c = circle((0.0, 0.0), 0.2, n=64)
    body_in_stream("c", [c], 3.0, 0.04, adapt=True)
    assert "warning" not in capsys.readouterr().err
    body_in_stream("c", [c], 3.0, 0.04, adapt=True, ghost_spacing=0.02)
    err = capsys.readouterr().err
    assert "warpsph: warning: c: ghosts 0.02 apart, coarser than half the wall fluid's spacing 0.02" in err
    body_in_stream("c", [c], 3.0, 0.04, ghost_refine=1)
    assert "ghosts 0.04 apart" in capsys.readouterr().err


def test_body_in_stream_refined_zone_reaches_across_the_shock_layer():
    """With adapt and no body_distance, the refined zone reaches twice the bow shock's stand-off from the body
    (Billig's correlation for a nose radius of half the extent across the stream: the cylinder's in 2D, the
    sphere's in 3D), or 5 dx where that is farther; a body_distance given is kept."""
    R = 0.2
    c = circle((0.0, 0.0), R, n=128)
    for mach, dx in ((2.0, 0.06), (4.0, 0.032), (6.0, 0.02)):
        standoff = 0.386 * math.exp(4.67 / mach ** 2) * R
        bd = body_in_stream("c", [c], mach, dx, adapt=True).options.body_distance
        assert bd > standoff and abs(bd - 2.0 * standoff) < 1e-12
    assert abs(body_in_stream("c", [c], 3.0, 0.056, adapt=True).options.body_distance - 0.28) < 1e-12  # 5 dx
    assert body_in_stream("c", [c], 2.0, 0.06, adapt=True, body_distance=0.3).options.body_distance == 0.3
    # a flat-faced body: its height across the stream is the nose's size
    plate = Polygon(np.array([[-0.05, -0.3], [0.05, -0.3], [0.05, 0.3], [-0.05, 0.3]]))
    bd = body_in_stream("p", [plate], 3.0, 0.02, adapt=True, ghost_layout="lattice").options.body_distance
    assert abs(bd - 2.0 * 0.386 * math.exp(4.67 / 9.0) * 0.3) < 1e-12
    from warpsph.bodies import sphere
    ball = sphere((0.0, 0.0, 0.0), 0.1, 2)
    sc = body_in_stream("s", [ball], 1.5, 0.02, adapt=True, half_width=0.3)
    across = float(np.ptp(ball.vertices[:, 1]))  # the mesh's extent: a little under the sphere's diameter
    assert abs(sc.options.body_distance - 2.0 * 0.143 * math.exp(3.24 / 2.25) * 0.5 * across) < 1e-12
