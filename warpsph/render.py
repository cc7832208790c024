"""Pictures of snapshots: kernel-interpolated fields on a pixel grid (on the device), drawn with matplotlib.

  warpsph render OUT [--field rho] [--time T] [--out PNG] [--gif GIF] [--clim LO,HI] [--cmap NAME] [--log]
                     [--window X0,X1,Y0,Y1] [--pixels NX] [--slice z=0.5 | --project z[:mean] | --radial]
                     [--interp shepard|linear|plain]

OUT is a snapshot file or a run folder (then the snapshot nearest to --time, by default the last).
2D fields, and 3D slices through an axis-aligned plane, are interpolated with the SPH kernel onto pixels
(warpsph.interp: A(X) = sum_b V_b A_b W(X - x_b, h_b) / sum_b V_b W, each particle with its own h), so an
adaptive run, whose particles differ in size, is drawn as the continuum it stands for, without holes.
A 3D snapshot can instead be integrated along an axis (`--project z`): the column integral
sum_b V_b A_b F(R_b / h_b) / h_b^2 with F the kernel integrated along the line of sight (of rho: the column
density), or with `z:mean` its mean along the line (divided by the column of ones); a body's silhouette is
drawn over it.
Pixels that no fluid particle's support reaches (bodies, voids) are light grey; the bodies of the run's
scene are drawn over them with their outline when the run folder's run.json names a scene that can be
rebuilt. matplotlib's imshow draws the picture: axes with coordinates, aspect ratio 1, a colour bar outside
the field, the title above it (PyVista's screenshots have neither axes nor a free layout).
1D snapshots are drawn as a profile of the fluid, over the scene's region of interest, with the scene's
exact solution over it when it has one.
`--radial` plots a 2D or 3D run's particles against their distance from the origin with the scene's exact
radial solution (warpsph.profiles).
Fields: any stored scalar (rho, p, e, h, m, alpha, cs, div_v, shock, ds), vx, vy, vz (the components the
snapshot has), vr (along the radius from the origin), speed, mach (|v| / cs), entropy (p / rho^gamma) and schlieren (exp(-k |grad rho| / max |grad rho|)
on the pixel grid, k = 10).
"""
import glob
import json
import os
import sys

import numpy as np

from warpsph import io
from warpsph.errors import WarpsphError
from warpsph.geometry import mesh_section

DERIVED = ("vx", "vy", "vz", "vr", "speed", "mach", "entropy", "schlieren")
SCHLIEREN_K = 10.0


def field_values(d, field):
    if field in ("vx", "vy", "vz"):
        k = "xyz".index(field[1])
        if d["v"].shape[1] <= k:
            raise WarpsphError(f"field {field!r} does not exist in a {d['v'].shape[1]}D snapshot")
        return d["v"][:, k]
    if field == "vr":
        # the velocity along the radius from the origin (the centre of the blast and implosion scenes)
        x = np.asarray(d["x"], dtype=np.float64)
        r = np.linalg.norm(x, axis=1)
        return np.einsum("ij,ij->i", np.asarray(d["v"], dtype=np.float64), x) / np.maximum(r, 1e-300)
    if field == "speed":
        return np.linalg.norm(d["v"], axis=1)
    if field == "mach":
        return np.linalg.norm(d["v"], axis=1) / np.maximum(d["cs"], 1e-300)
    if field == "entropy":
        g = float(d["attrs"]["gamma"]) if "attrs" in d else 1.4
        return np.asarray(d["p"], dtype=np.float64) / np.asarray(d["rho"], dtype=np.float64) ** g
    if field == "schlieren":
        return np.asarray(d["rho"], dtype=np.float64)
    if field not in d or field == "attrs" or np.ndim(d[field]) != 1:
        dim = d["v"].shape[1]
        names = sorted(k for k in d if k != "attrs" and np.ndim(d[k]) == 1) + \
            [f for f in DERIVED if not (f in ("vy", "vz") and "xyz".index(f[1]) >= dim)]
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


def run_scene_of(snapshot):
    """The scene a snapshot's run was made from, rebuilt from the run folder's run.json (its bodies, exact
    solution and region of interest), or None (with a note on stderr) where that cannot be done."""
    from warpsph.run import build_scene, load_scene_module, resolve_scene, scene_signature
    rec = os.path.join(os.path.dirname(os.path.abspath(snapshot)), "run.json")
    if not os.path.exists(rec):
        return None
    try:
        r = json.load(open(rec))
        words = r.get("command", "").split()
        path = None
        if "run" in words and words.index("run") + 1 < len(words):
            cand = words[words.index("run") + 1]
            if cand.endswith(".py") and os.path.isfile(cand):
                path = cand
        path = path or resolve_scene(r["scene"])
        sig = scene_signature(load_scene_module(path))
        return build_scene(path, {k: v for k, v in r.get("params", {}).items() if k in sig})
    except Exception as exc:  # a picture without bodies or exact solution is still a picture
        print(f"note: could not rebuild the run's scene from {rec} ({exc}); drawing without its bodies and "
              f"exact solution", file=sys.stderr)
        return None


def _parse_slice(text, dim, lo, hi):
    try:
        axis, val = text.split("=")
        k = "xyz".index(axis.strip())
        val = float(val)
    except ValueError:
        raise WarpsphError(f"--slice {text!r} must be AXIS=VALUE with AXIS one of x, y, z (e.g. z=0.5)") from None
    if k >= dim:
        raise WarpsphError(f"--slice {text!r}: a {dim}D snapshot has no axis {axis}")
    if not (lo[k] <= val <= hi[k]):
        raise WarpsphError(f"--slice {text!r} lies outside the particles' extent along {axis}, "
                           f"[{lo[k]:.4g}, {hi[k]:.4g}]")
    return k, val


def render(snapshot, field="rho", out=None, all_tags=False, clim=None, cmap="viridis", window=None,
           title=None, exact=None, pixels=None, log=False, slice=None, interp="shepard", device="cpu",
           scene="auto", project=None, radial=False):
    """Render one snapshot to a PNG; returns the PNG path. window: (x0, x1, y0, y1) in the picture's plane."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import colormaps, colors

    if cmap not in colormaps:
        raise WarpsphError(f"unknown colour map {cmap!r}; matplotlib knows e.g. viridis, magma, inferno, plasma, "
                           f"cividis, gray, coolwarm, RdBu_r, jet")
    d = io.load(snapshot)
    attrs = d["attrs"]
    dim = int(attrs.get("dim", d["x"].shape[1]))
    sel = _select(d, all_tags)
    if len(sel["m"]) == 0:
        raise WarpsphError(f"{snapshot!r} holds no fluid particles (use --all-tags to draw every particle)")
    vals = field_values(sel, field)
    out = out or os.path.splitext(snapshot)[0] + f"_{field}.png"
    sc = run_scene_of(snapshot) if scene == "auto" else scene
    t = float(attrs["time"])
    title = title or f"{attrs.get('scene', '')}: {field}, t = {t:.4g}, N = {len(vals)}"
    if radial:
        from warpsph.profiles import radial_profile
        if dim == 1:
            raise WarpsphError("--radial needs a 2D or 3D snapshot; a 1D one is drawn as a profile already")
        return radial_profile(sel["x"], vals, field, out, title, sc.exact if (exact is None and sc is not None)
                              else exact, t)
    if dim == 1:
        if exact is None and sc is not None:
            exact = sc.exact
        view = getattr(sc, "view", None) if sc is not None else None
        from warpsph.profiles import profile
        return profile(sel["x"][:, 0], vals, field, out, title, exact, t, view)
    x = np.asarray(sel["x"], dtype=np.float64)
    lo, hi = x.min(axis=0), x.max(axis=0)
    axes = [0, 1]
    plane = None
    column = None
    if project:
        column = _parse_project(project, dim, slice)
        k = column[0]
        axes = [a for a in range(3) if a != k]
        title += f", {'mean' if column[1] == 'mean' else 'column integral'} along {'xyz'[k]}"
    elif dim == 3:
        k, val = _parse_slice(slice or f"z={0.5 * (lo[2] + hi[2])}", dim, lo, hi)
        axes = [a for a in range(3) if a != k]
        if abs(val) < 1e-9 * max(float(hi[k] - lo[k]), 1e-300):
            val = 0.0  # the middle of a symmetric domain, not -8e-11
        plane = (k, val)
        title += f", slice {'xyz'[k]} = {val:.4g}"
    elif slice:
        raise WarpsphError(f"--slice {slice!r} needs a 3D snapshot; this one is {dim}D")
    a0, a1 = axes
    if window is None:
        window = (lo[a0], hi[a0], lo[a1], hi[a1])
    x0, x1, y0, y1 = (float(v) for v in window)
    if not (x1 > x0 and y1 > y0):
        raise WarpsphError(f"--window {window!r} must be X0,X1,Y0,Y1 with X1 > X0 and Y1 > Y0")
    if x1 < lo[a0] or x0 > hi[a0] or y1 < lo[a1] or y0 > hi[a1]:
        raise WarpsphError(f"--window {x0:g},{x1:g},{y0:g},{y1:g} misses the particles, which span "
                           f"[{lo[a0]:.4g}, {hi[a0]:.4g}] x [{lo[a1]:.4g}, {hi[a1]:.4g}]")
    spacing = (np.asarray(sel["m"]) / np.asarray(sel["rho"])) ** (1.0 / dim)
    if pixels:
        nx = int(pixels)
    else:
        # about two pixels per smallest spacing, 200 to 2000 across
        nx = int(np.clip(2.0 * (x1 - x0) / max(float(spacing.min()), 1e-12), 200, 2000))
    ny = max(2, int(round(nx * (y1 - y0) / (x1 - x0))))
    ny = min(ny, 4000)
    px = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
    py = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
    P, Q = np.meshgrid(px, py, indexing="ij")
    from warpsph.interp import interpolate
    from warpsph.interp import project as column_of
    V = np.asarray(sel["m"]) / np.asarray(sel["rho"])
    if column is not None:
        img, _ = column_of(x, sel["h"], V, vals, np.column_stack([P.ravel(), Q.ravel()]), column[0], mode=column[1],
                           device=device)
    else:
        pts = np.zeros((nx * ny, dim))
        pts[:, a0], pts[:, a1] = P.ravel(), Q.ravel()
        if plane is not None:
            pts[:, plane[0]] = plane[1]
        img, _ = interpolate(x, sel["h"], V, vals, pts, mode=interp, device=device)
    img = img.reshape(nx, ny)
    if field == "schlieren":
        gx, gy = np.gradient(img, px, py)
        g = np.hypot(gx, gy)
        gmax = np.nanmax(g) if np.any(np.isfinite(g)) else 1.0
        img = np.exp(-SCHLIEREN_K * g / max(gmax, 1e-300))
        cmap = "gray" if cmap == "viridis" else cmap
    cm = colormaps[cmap].with_extremes(bad="0.82")
    finite = img[np.isfinite(img)]
    if clim is None and finite.size:
        clim = (float(finite.min()), float(finite.max()))
    if log:
        if clim is not None and clim[0] <= 0:
            raise WarpsphError(f"--log needs a positive colour range; {field} reaches {clim[0]:.4g} "
                               f"(give --clim LO,HI with LO > 0)")
        norm = colors.LogNorm(*clim) if clim else colors.LogNorm()
    else:
        norm = colors.Normalize(*clim) if clim else None
    aspect = (y1 - y0) / (x1 - x0)
    wide = aspect < 0.35
    fw = 9.0
    fh = float(np.clip(fw * aspect * (0.95 if wide else 0.82) + (1.6 if wide else 1.0), 2.6, 10.0))
    fig, ax = plt.subplots(figsize=(fw, fh))
    im = ax.imshow(img.T, origin="lower", extent=(x0, x1, y0, y1), cmap=cm, norm=norm, interpolation="nearest")
    ax.set_aspect(1.0)
    ax.set_xlabel("xyz"[a0])
    ax.set_ylabel("xyz"[a1])
    ax.set_title(title, fontsize=10)
    _draw_bodies(ax, sc, plane, dim, axes if column is not None else None)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    label = {"schlieren": "schlieren exp(-k |grad rho| / max)", "entropy": "entropy p / rho^gamma"}.get(field, field)
    if column is not None:
        label = f"mean of {label} along {'xyz'[column[0]]}" if column[1] == "mean" else \
            f"column integral of {label}, d{'xyz'[column[0]]}"
    if wide:
        fig.colorbar(im, ax=ax, orientation="horizontal", fraction=0.12, pad=0.25 if aspect < 0.15 else 0.18,
                     label=label)
    else:
        fig.colorbar(im, ax=ax, fraction=0.046 * max(min(aspect, 1.5), 0.5), pad=0.03, label=label)
    fig.savefig(out, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return out


def _parse_project(text, dim, slice):
    """--project AXIS or AXIS:mean -> (axis index, "integral" or "mean")."""
    if dim != 3:
        raise WarpsphError(f"--project {text!r} needs a 3D snapshot; this one is {dim}D")
    if slice:
        raise WarpsphError(f"--project and --slice exclude each other (got --project {text!r}, --slice {slice!r})")
    axis, _, how = text.strip().partition(":")
    how = how or "integral"
    if axis not in ("x", "y", "z") or how not in ("integral", "mean"):
        raise WarpsphError(f"--project {text!r} must be AXIS or AXIS:mean with AXIS one of x, y, z (e.g. z, z:mean)")
    return "xyz".index(axis), how


def _draw_bodies(ax, sc, plane, dim, project_axes=None):
    """The scene's bodies, filled grey with their outline: 2D polygons, a 3D mesh's cut by the slice plane, or a 3D
    mesh's silhouette in a projection (its triangles projected onto the picture's two axes)."""
    walls = getattr(sc, "walls", None) if sc is not None else None
    if walls is None:
        return
    from matplotlib.patches import Polygon as Patch
    for b in walls.bodies:
        verts = getattr(b, "vertices", None)
        if verts is None:
            continue
        if dim == 2:
            loops = [np.asarray(verts)[:, :2]]
        elif project_axes is not None and hasattr(b, "faces"):
            tri = np.asarray(verts)[np.asarray(b.faces)][:, :, project_axes]
            for t in tri:
                ax.add_patch(Patch(t, closed=True, facecolor="0.6", edgecolor="0.6", lw=0.3, zorder=3))
            continue
        elif plane is not None and hasattr(b, "faces"):
            loops = mesh_section(np.asarray(verts), np.asarray(b.faces), *plane)
        else:
            continue
        for loop in loops:
            ax.add_patch(Patch(loop, closed=True, facecolor="0.6", edgecolor="black", lw=0.8, zorder=3))


def render_series(path, field="rho", gif=None, all_tags=False, clim=None, fps=8, **kw):
    """A GIF, or with a path ending in .mp4 a video (needs imageio-ffmpeg), of every snapshot of a run folder
    (colour range fixed over the series)."""
    files = snapshots(path)
    kw.setdefault("scene", run_scene_of(files[-1]))
    if clim is None and kw.get("project") and not str(kw["project"]).endswith(":mean"):
        raise WarpsphError(f"--gif with --project {kw['project']} needs --clim LO,HI: the column integrals' range is "
                           f"not the particles' (render one snapshot first to see it)")
    if clim is None:
        clim = series_clim(files, field, all_tags)
    gif = gif or os.path.join(path if os.path.isdir(path) else os.path.dirname(path), f"{field}.gif")
    video = gif.lower().endswith(".mp4")
    if video:
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise WarpsphError(f"{gif!r}: an .mp4 needs imageio-ffmpeg (pip install imageio imageio-ffmpeg); "
                               f"a .gif needs nothing more") from None
    frames = []
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        for k, f in enumerate(files):
            frames.append(render(f, field, os.path.join(tmp, f"frame{k:05d}.png"), all_tags, clim, **kw))
        (_write_mp4 if video else _write_gif)(frames, gif, fps)
    return gif


def series_clim(files, field, all_tags=False):
    """The colour range of a series: the field's range over every snapshot's particles; for a 2D or 3D
    schlieren, which is drawn from the picture's own gradient, the picture's range (exp(-k), 1]."""
    lo, hi = np.inf, -np.inf
    for f in files:
        d = io.load(f)
        if field == "schlieren" and d["x"].shape[1] > 1:
            return (float(np.exp(-SCHLIEREN_K)), 1.0)
        v = field_values(_select(d, all_tags), field)
        if len(v):
            lo, hi = min(lo, float(v.min())), max(hi, float(v.max()))
    return (lo, hi)


def _write_mp4(frames, path, fps):
    """An H.264 video of the frames, each padded with white to the largest frame's size (rounded up to 16, the
    codec's macro block), so that no frame is rescaled."""
    import imageio.v2 as imageio
    from PIL import Image
    imgs = [Image.open(f).convert("RGB") for f in frames]
    w = max(i.size[0] for i in imgs)
    h = max(i.size[1] for i in imgs)
    w, h = -(-w // 16) * 16, -(-h // 16) * 16
    with imageio.get_writer(path, fps=fps, codec="libx264", quality=8, macro_block_size=16) as out:
        for i in imgs:
            canvas = Image.new("RGB", (w, h), "white")
            canvas.paste(i, (0, 0))
            out.append_data(np.asarray(canvas))


def _write_gif(frames, gif, fps):
    from PIL import Image
    imgs = [Image.open(f).convert("P", palette=Image.ADAPTIVE) for f in frames]
    imgs[0].save(gif, save_all=True, append_images=imgs[1:], duration=int(1000 / fps), loop=0)
