"""Rendering: `warpsph render` draws 1D profiles and 2D fields headless, and a GIF of a series."""
import os

import numpy as np
import pytest

from tests.conftest import SCENES
from warpsph.cli import main

pv = pytest.importorskip("pyvista")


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


def test_render_1d_profile_and_bad_field(tmp_path, capsys):
    out = str(tmp_path / "tube")
    assert main(["run", os.path.join(SCENES, "shock_tube.py"), "-p", "nx=50", "--out", out, "--device", "cpu",
                 "--quiet"]) == 0
    png = str(tmp_path / "rho.png")
    assert main(["render", out, "--out", png]) == 0
    _png_ok(png)
    capsys.readouterr()
    assert main(["render", out, "--field", "nonsense"]) == 2
    err = capsys.readouterr().err
    assert "unknown field 'nonsense'" in err and "rho" in err
    assert main(["render", str(tmp_path / "missing")]) == 2
