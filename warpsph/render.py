"""Pictures of snapshots: PyVista off-screen for 2D/3D fields, matplotlib for 1D profiles.

  warpsph render OUT [--field rho] [--time T] [--out PNG] [--gif GIF] [--all-tags] [--clim LO,HI]

OUT is a snapshot file or a run folder (then the snapshot nearest to --time, by default the last).
2D snapshots are drawn as coloured points seen from above, 3D ones as the particles of a slab one
smoothing length thick about the mid-plane z (a slice); 1D as a profile line, with the exact
solution over it when the scene provides one. Works without a display (PyVista renders
off-screen). Fields: any stored scalar (rho, p, e, h, m, alpha, cs, div_v, shock, ds), vx, vy,
vz, speed, mach (|v| / cs), and tag.
"""
import glob
import os

import numpy as np

from warpsph import io
from warpsph.errors import WarpsphError

DERIVED = ("vx", "vy", "vz", "speed", "mach")


def field_values(d, field):
    if field in ("vx", "vy", "vz"):
        k = "xyz".index(field[1])
        if d["v"].shape[1] <= k:
            raise WarpsphError(f"field {field!r} does not exist in a {d['v'].shape[1]}D snapshot")
        return d["v"][:, k]
    if field == "speed":
        return np.linalg.norm(d["v"], axis=1)
    if field == "mach":
        return np.linalg.norm(d["v"], axis=1) / np.maximum(d["cs"], 1e-300)
    if field not in d or field == "attrs" or np.ndim(d[field]) != 1:
        names = sorted(k for k in d if k != "attrs" and np.ndim(d[k]) == 1) + list(DERIVED)
        raise WarpsphError(f"unknown field {field!r}; fields in this snapshot: {', '.join(names)}")
    return np.asarray(d[field], dtype=np.float64)


def snapshots(path):
    """Snapshot files of a run folder (sorted) or the one file given."""
    if os.path.isdir(path):
        files = sorted(glob.glob(os.path.join(path, "*_[0-9][0-9][0-9][0-9][0-9].h5")))
        if not files:
            raise WarpsphError(f"no snapshots (*_NNNNN.h5) in {path!r}")
        return files
    if not os.path.exists(path):
        raise WarpsphError(f"{path!r} is neither a snapshot nor a run folder")
    return [path]


def pick(path, time=None):
    files = snapshots(path)
    if time is None or len(files) == 1:
        return files[-1]
    times = [float(io.load(f)["attrs"]["time"]) for f in files]
    return files[int(np.argmin(np.abs(np.asarray(times) - time)))]


def _select(d, all_tags):
    keep = np.ones(len(d["m"]), dtype=bool) if all_tags else (d["tag"] == 0)
    return {k: (v[keep] if isinstance(v, np.ndarray) and len(v) == len(keep) else v) for k, v in d.items()}


def render(snapshot, field="rho", out=None, all_tags=False, clim=None, cmap="viridis", window=None,
           title=None, exact=None):
    """Render one snapshot to a PNG; returns the PNG path."""
    d = io.load(snapshot)
    attrs = d["attrs"]
    dim = int(attrs.get("dim", d["x"].shape[1]))
    d = _select(d, all_tags)
    if len(d["m"]) == 0:
        raise WarpsphError(f"{snapshot!r} holds no fluid particles (use --all-tags to draw every particle)")
    vals = field_values(d, field)
    out = out or os.path.splitext(snapshot)[0] + f"_{field}.png"
    title = title or f"{attrs.get('scene', '')}  {field}  t = {float(attrs['time']):.4g}  N = {len(vals)}"
    if dim == 1:
        return _profile(d["x"][:, 0], vals, field, out, title, exact, float(attrs["time"]))
    import pyvista as pv
    x = d["x"]
    if dim == 3:
        zc = 0.5 * (x[:, 2].min() + x[:, 2].max())
        slab = np.abs(x[:, 2] - zc) < np.median(d["h"])
        x, vals = x[slab], vals[slab]
        title += f"  (slice z = {zc:.3g})"
    pts = np.zeros((len(x), 3))
    pts[:, :2] = x[:, :2]
    ex_, ey_ = max(np.ptp(pts[:, 0]), 1e-12), max(np.ptp(pts[:, 1]), 1e-12)
    if window is None:
        # the picture's aspect follows the data's, plus room for the title and the colour bar
        w = 1200
        window = (w, int(min(1000, max(260, (w - 200) * ey_ / ex_ + 120))))
    cloud = pv.PolyData(pts)
    cloud[field] = vals
    p = pv.Plotter(off_screen=True, window_size=window)
    p.set_background("white")
    # points about one particle spacing wide on screen
    pix = min((window[0] - 200) / ex_, (window[1] - 120) / ey_)
    size = float(np.clip(0.9 * pix * np.median(d["h"]) / 1.2, 1.0, 40.0))
    p.add_mesh(cloud, scalars=field, cmap=cmap, clim=clim, point_size=size, render_points_as_spheres=False,
               scalar_bar_args={"title": field, "color": "black", "vertical": True, "position_x": 0.88,
                                "position_y": 0.1, "height": 0.75, "width": 0.05})
    p.add_text(title, font_size=10, color="black")
    p.view_xy()
    p.camera.tight(padding=0.05)
    p.camera.zoom(0.86)  # room for the colour bar on the right
    p.screenshot(out)
    p.close()
    return out


def _profile(x, vals, field, out, title, exact, t):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    o = np.argsort(x)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(x[o], vals[o], ".", ms=3, label="warpsph")
    if exact is not None and field in ("rho", "p", "vx"):
        xs = np.linspace(x.min(), x.max(), 2000)
        ex = exact(xs, t)
        key = {"rho": "rho", "p": "p", "vx": "u"}[field]
        if key in ex:
            ax.plot(xs, ex[key], "k-", lw=1, label="exact")
    ax.set_xlabel("x")
    ax.set_ylabel(field)
    ax.set_title(title, fontsize=9)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def render_series(path, field="rho", gif=None, all_tags=False, clim=None, fps=8):
    """A GIF of every snapshot of a run folder (colour range fixed over the series)."""
    files = snapshots(path)
    if clim is None:
        lo, hi = np.inf, -np.inf
        for f in files:
            v = field_values(_select(io.load(f), all_tags), field)
            if len(v):
                lo, hi = min(lo, float(v.min())), max(hi, float(v.max()))
        clim = (lo, hi)
    gif = gif or os.path.join(path if os.path.isdir(path) else os.path.dirname(path), f"{field}.gif")
    frames = []
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        for k, f in enumerate(files):
            frames.append(render(f, field, os.path.join(tmp, f"frame{k:05d}.png"), all_tags, clim))
        _write_gif(frames, gif, fps)
    return gif


def _write_gif(frames, gif, fps):
    try:
        import imageio.v2 as imageio
    except ImportError:
        from PIL import Image
        imgs = [Image.open(f).convert("P", palette=Image.ADAPTIVE) for f in frames]
        imgs[0].save(gif, save_all=True, append_images=imgs[1:], duration=int(1000 / fps), loop=0)
        return
    imageio.mimsave(gif, [imageio.imread(f) for f in frames], duration=1.0 / fps, loop=0)


def surface_table(snapshot, walls, band=2.0, gamma=None, p_inf=None, q_inf=None):
    """Pressure along a body surface: for fluid particles within `band` spacings of the wall, the
    nearest surface point's arc position is approximated by x (chord-wise); returns x, side (+1 upper,
    -1 lower by the normal's y sign), p and, when p_inf and q_inf are given, Cp."""
    d = _select(io.load(snapshot), False)
    dist, nrm = walls.query(d["x"])
    spacing = (d["m"] / d["rho"]) ** (1.0 / d["x"].shape[1])
    near = dist < band * spacing
    x = d["x"][near, 0]
    side = np.sign(nrm[near, 1]) if d["x"].shape[1] > 1 else np.ones(near.sum())
    p = d["p"][near]
    out = {"x": x, "side": side, "p": p}
    if p_inf is not None and q_inf:
        out["cp"] = (p - p_inf) / q_inf
    return out
