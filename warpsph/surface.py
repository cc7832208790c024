"""A 3D body's surface coloured by a field of the fluid next to it, drawn off-screen with PyVista.

    warpsph render OUT --surface [--field p]

Each vertex of the scene's triangle-mesh bodies gets the field interpolated from the fluid particles
(warpsph.interp, Shepard-normalised: at the wall the fluid lies on one side only, and the normalised sum is
the kernel-weighted mean of the fluid within a support of the vertex). The view looks at the body from
upstream and to one side, with the field's colour bar, the scene, time and particle count in the title.
"""
import numpy as np

from warpsph import io
from warpsph.errors import WarpsphError


def surface_values(d, body, field="p", device="cpu"):
    """The field at each vertex of `body` (a TriMesh) from the snapshot's fluid particles `d` (a loaded
    snapshot); NaN where no fluid particle's support reaches the vertex."""
    from warpsph.interp import interpolate
    from warpsph.render import _select, field_values
    sel = _select(d, False)
    vals = field_values(sel, field)
    V = np.asarray(sel["m"]) / np.asarray(sel["rho"])
    out, _ = interpolate(sel["x"], sel["h"], V, vals, np.asarray(body.vertices, dtype=np.float64), mode="shepard",
                         device=device)
    return out


def render_surface(snapshot, field="p", out=None, scene=None, clim=None, cmap="viridis", device="cpu"):
    """A PNG of the scene's 3D bodies coloured by `field`; returns its path."""
    import os
    d = io.load(snapshot)
    dim = d["x"].shape[1]
    if dim != 3:
        raise WarpsphError(f"--surface draws a 3D body's surface; {snapshot!r} is {dim}D")
    bodies = [b for b in (scene.walls.bodies if scene is not None and scene.walls is not None else [])
              if hasattr(b, "faces")]
    if not bodies:
        raise WarpsphError(f"--surface needs the run's scene with a 3D body: none could be rebuilt for {snapshot!r} "
                           f"(its run folder's run.json names the scene)")
    try:
        import pyvista as pv
    except ImportError:
        raise WarpsphError("--surface needs pyvista: pip install -e '.[render]'") from None
    pv.OFF_SCREEN = True
    out = out or os.path.splitext(snapshot)[0] + f"_surface_{field}.png"
    plotter = pv.Plotter(off_screen=True, window_size=(1000, 750))
    allv = []
    for b in bodies:
        v = surface_values(d, b, field, device)
        allv.append(v)
        faces = np.hstack([np.full((len(b.faces), 1), 3), np.asarray(b.faces)]).ravel()
        mesh = pv.PolyData(np.asarray(b.vertices, dtype=np.float64), faces)
        mesh.point_data[field] = v
        plotter.add_mesh(mesh, scalars=field, cmap=cmap, clim=clim, nan_color="lightgrey", smooth_shading=True,
                         scalar_bar_args={"title": field, "vertical": True})
    t = float(d["attrs"]["time"])
    plotter.add_text(f"{d['attrs'].get('scene', '')}: {field} on the surface, t = {t:.4g}, "
                     f"N = {int(np.count_nonzero(d['tag'] == 0))}", font_size=10)
    plotter.show_axes()
    plotter.camera_position = [(-3.0, -2.0, 1.5), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
    plotter.reset_camera()
    plotter.screenshot(out)
    plotter.close()
    if not np.any(np.isfinite(np.concatenate(allv))):
        raise WarpsphError(f"no fluid particle reaches the body's surface in {snapshot!r}")
    return out
