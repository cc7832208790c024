"""Rendering: `warpsph render` draws 1D profiles and kernel-interpolated 2D fields headless, and a GIF of a series."""
import os

import numpy as np
import pytest

from tests.conftest import SCENES
from warpsph.cli import main

pytest.importorskip("matplotlib")


def _png_ok(path, min_colours=8):
    from PIL import Image
    img = np.asarray(Image.open(path).convert("RGB"))
    assert img.shape[0] > 100 and img.shape[1] > 100
    # a real picture: many distinct colours, not a blank canvas
    assert len(np.unique(img.reshape(-1, 3), axis=0)) >= min_colours


def test_render_2d_field_and_gif(tmp_path, capsys):
    out = str(tmp_path / "run")
    assert main(["run", os.path.join(SCENES, "wall_shock.py"), "-p", "dim=2", "-p", "nx=40", "--t-end", "0.2",
                 "--output-dt", "0.1", "--out", out, "--device", "cpu", "--quiet"]) == 0
    png = str(tmp_path / "p.png")
    assert main(["render", out, "--field", "p", "--out", png]) == 0
    _png_ok(png)
    assert main(["render", out, "--field", "mach", "--time", "0.1", "--out", str(tmp_path / "m.png")]) == 0
    _png_ok(str(tmp_path / "m.png"))
    gif = str(tmp_path / "rho.gif")
    assert main(["render", out, "--gif", gif]) == 0
    from PIL import Image
    assert Image.open(gif).n_frames == 3
    # a series' colour range: the particles' range of a field over all snapshots, but the picture's own
    # (exp(-k), 1] for a schlieren, which is drawn from the image's gradient, not from rho
    from warpsph import io
    from warpsph.render import SCHLIEREN_K, series_clim, snapshots
    files = snapshots(out)
    rho = np.concatenate([io.load(f)["rho"][io.load(f)["tag"] == 0] for f in files])
    assert series_clim(files, "rho") == (float(rho.min()), float(rho.max()))
    assert series_clim(files, "schlieren") == (float(np.exp(-SCHLIEREN_K)), 1.0)
    assert main(["render", out, "--field", "schlieren", "--gif", str(tmp_path / "s.gif")]) == 0
    # a video of the series: as many frames as snapshots, every frame the same size
    import imageio.v2 as imageio
    mp4 = str(tmp_path / "rho.mp4")
    assert main(["render", out, "--gif", mp4]) == 0
    frames = [f for f in imageio.get_reader(mp4, format="FFMPEG")]  # its len() is inf: no list()
    assert len(frames) == 3 and len({f.shape for f in frames}) == 1 and frames[0].shape[0] > 100


def test_render_1d_profile_and_bad_field(tmp_path, capsys):
    out = str(tmp_path / "tube")
    assert main(["run", os.path.join(SCENES, "shock_tube.py"), "-p", "nx=50", "--out", out, "--device", "cpu",
                 "--quiet"]) == 0
    png = str(tmp_path / "rho.png")
    capsys.readouterr()
    assert main(["render", out, "--out", png]) == 0
    _png_ok(png)
    # the run's scene is rebuilt from run.json: its exact solution and region of interest are drawn
    assert "could not rebuild" not in capsys.readouterr().err
    from warpsph.render import run_scene_of
    sc = run_scene_of(os.path.join(out, "shock_tube_00001.h5"))
    assert sc is not None and sc.view[0] == (0.0, 1.0) and sc.exact is not None
    assert main(["render", out, "--field", "nonsense"]) == 2
    err = capsys.readouterr().err
    assert "unknown field 'nonsense'" in err and "rho" in err
    assert main(["render", str(tmp_path / "missing")]) == 2


def test_interpolated_picture_has_no_holes_and_bad_options_are_named(tmp_path, capsys):
    from warpsph import io
    from warpsph.interp import interpolate
    out = str(tmp_path / "run")
    assert main(["run", os.path.join(SCENES, "wall_shock.py"), "-p", "dim=2", "-p", "nx=40", "--t-end", "0.1",
                 "--out", out, "--device", "cpu", "--quiet"]) == 0
    snap = os.path.join(out, "wall_shock_00001.h5")
    d = io.load(snap)
    f = d["tag"] == 0
    x = d["x"][f]
    lo, hi = x.min(axis=0), x.max(axis=0)
    # every pixel inside the fluid's extent gets a value: no hole between particles of any size
    px = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], 200), np.linspace(lo[1], hi[1], 20), indexing="ij"),
                  -1).reshape(-1, 2)
    v, cover = interpolate(x, d["h"][f], d["m"][f] / d["rho"][f], d["rho"][f], px)
    assert np.all(np.isfinite(v)) and v.min() >= d["rho"][f].min() - 1e-12 and v.max() <= d["rho"][f].max() + 1e-12
    for field in ("schlieren", "entropy", "div_v"):
        png = str(tmp_path / f"{field}.png")
        assert main(["render", snap, "--field", field, "--out", png]) == 0
        _png_ok(png)
    assert main(["render", snap, "--window", "0.2,0.6,0,0.1", "--cmap", "magma", "--pixels", "300",
                 "--out", str(tmp_path / "zoom.png")]) == 0
    _png_ok(str(tmp_path / "zoom.png"))
    # a colour range and a window that start below zero are values, not options
    assert main(["render", snap, "--field", "div_v", "--clim", "-3,1", "--window", "-0.5,0.6,-1,0.1",
                 "--out", str(tmp_path / "neg.png")]) == 0
    _png_ok(str(tmp_path / "neg.png"))
    capsys.readouterr()
    for args, words in ((["--cmap", "nocmap"], "unknown colour map 'nocmap'"),
                        (["--window", "5,6,5,6"], "misses the particles"),
                        (["--window", "1,2,3"], "must be four numbers"),
                        (["--slice", "z=0"], "needs a 3D snapshot"),
                        (["--field", "vz"], "does not exist in a 2D snapshot"),
                        (["--field", "vy", "--log"], "--log needs a positive colour range")):
        assert main(["render", snap, "--out", str(tmp_path / "bad.png")] + args) == 2, args
        assert words in capsys.readouterr().err, args


def test_render_3d_slice_is_interpolated(tmp_path, capsys):
    out = str(tmp_path / "sph")
    assert main(["run", "sphere3d", "-p", "dx=0.05", "--t-end", "0.01", "--out", out, "--device", "cpu",
                 "--quiet"]) == 0
    png = str(tmp_path / "slice.png")
    assert main(["render", out, "--field", "p", "--slice", "z=0", "--out", png]) == 0
    _png_ok(png)
    capsys.readouterr()
    assert main(["render", out, "--slice", "z=9"]) == 2
    assert "outside the particles' extent along z" in capsys.readouterr().err
    # the column density along z, with the sphere's silhouette over it, and the mean along the line of sight
    png = str(tmp_path / "column.png")
    assert main(["render", out, "--field", "rho", "--project", "z", "--out", png]) == 0
    _png_ok(png)
    assert main(["render", out, "--field", "p", "--project", "y:mean", "--out", png]) == 0
    _png_ok(png)
    capsys.readouterr()
    # the sphere's surface coloured by p: higher at the nose than at the back after the impulsive start
    from warpsph import io
    from warpsph.render import pick, run_scene_of
    from warpsph.surface import surface_values
    png = str(tmp_path / "surface.png")
    assert main(["render", out, "--surface", "--field", "p", "--out", png]) == 0
    _png_ok(png, min_colours=50)
    snap = pick(out)
    body = run_scene_of(snap).walls.bodies[0]
    pv = surface_values(io.load(snap), body, "p")
    assert np.all(np.isfinite(pv))
    x = np.asarray(body.vertices)[:, 0]
    assert pv[np.argmin(x)] > pv[np.argmax(x)]
    capsys.readouterr()
    for args, words in ((["--project", "w"], "must be AXIS or AXIS:mean"),
                        (["--project", "z", "--slice", "z=0"], "exclude each other"),
                        (["--project", "z", "--gif", str(tmp_path / "a.gif")], "needs --clim")):
        assert main(["render", out] + args) == 2, args
        assert words in capsys.readouterr().err, args


def test_mesh_section_is_the_bodys_cut():
    """A sphere's mesh cut through its centre and off it: one closed loop, of the circle's area."""
    from warpsph.bodies import sphere
    from warpsph.geometry import mesh_section
    s = sphere(center=(0.1, -0.2, 0.3), radius=0.5, subdivisions=4)
    for z, r in ((0.3, 0.5), (0.6, np.sqrt(0.5 ** 2 - 0.3 ** 2))):
        loops = mesh_section(s.vertices, s.faces, 2, z)
        assert len(loops) == 1
        x, y = loops[0][:, 0], loops[0][:, 1]
        area = 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
        assert area == pytest.approx(np.pi * r * r, rel=0.02), (z, area)
        assert np.allclose(np.hypot(x - 0.1, y + 0.2), r, rtol=0.02)
    assert mesh_section(s.vertices, s.faces, 2, 2.0) == []


def test_radial_profile_of_a_blast_and_the_radial_velocity(tmp_path, capsys):
    """--radial draws a 2D Sedov run's particles against r with the exact solution; vr is the velocity along
    the radius: -1 everywhere in Noh's initial state (gas falling in at unit speed)."""
    from warpsph import io
    from warpsph.render import field_values
    out = str(tmp_path / "sedov")
    assert main(["run", "sedov", "-p", "n=24", "--t-end", "0.02", "--out", out, "--device", "cpu", "--quiet"]) == 0
    for field in ("rho", "p", "vr"):
        png = str(tmp_path / f"radial_{field}.png")
        assert main(["render", out, "--field", field, "--radial", "--out", png]) == 0
        _png_ok(png)
    noh = str(tmp_path / "noh")
    assert main(["run", "noh", "-p", "n=16", "--t-end", "0.01", "--output-dt", "0.01", "--out", noh, "--device",
                 "cpu", "--quiet"]) == 0
    d = io.load(os.path.join(noh, "noh_00000.h5"))
    assert np.allclose(field_values(d, "vr"), -1.0, atol=1e-12)
    capsys.readouterr()
    tube = str(tmp_path / "tube")
    assert main(["run", "shock_tube", "-p", "nx=50", "--t-end", "0.01", "--out", tube, "--device", "cpu",
                 "--quiet"]) == 0
    capsys.readouterr()
    assert main(["render", tube, "--radial"]) == 2
    assert "--radial needs a 2D or 3D snapshot" in capsys.readouterr().err
    assert main(["render", tube, "--surface"]) == 2
    assert "--surface draws a 3D body's surface" in capsys.readouterr().err
