"""Command line: `warpsph run SCENE.py ...`, `warpsph info`."""
import argparse
import os
import sys


def _parser():
    from warpsph import __version__
    ap = argparse.ArgumentParser(prog="warpsph", description="Adaptive-resolution compressible SPH on NVIDIA Warp")
    ap.add_argument("--version", action="version", version=f"warpsph {__version__}")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run a scene script")
    r.add_argument("scene", help="a shipped scene's name (warpsph scenes lists them) or the path to a scene script "
                                 "defining scene(**params); `warpsph run SCENE --help` lists its parameters")
    r.add_argument("-p", "--param", action="append", default=[], metavar="NAME=VALUE",
                   help="scene parameter (number, comma list of numbers, true/false or string); repeatable")
    r.add_argument("-o", "--option", action="append", default=[], metavar="NAME=VALUE",
                   help="solver option over the scene's choice (warpsph.scene.SolverOptions), e.g. "
                        "integrator=rk2 or fast_math=true; repeatable")
    r.add_argument("--device", default=None, help="cpu, cuda or cuda:N (default: cuda if available)")
    r.add_argument("--out", default=None, help="output directory (default: out/<scene name>)")
    r.add_argument("--t-end", type=float, default=None, help="override the scene's end time")
    r.add_argument("--output-dt", type=float, default=None, help="time between snapshots")
    r.add_argument("--precision", choices=("float32", "float64"), default=None)
    r.add_argument("--dry-run", action="store_true", help="print the stage list and particle count, run nothing")
    r.add_argument("--restart", default=None, metavar="FILE",
                   help="continue from a snapshot, in its own folder unless --out (later snapshots there are removed)")
    r.add_argument("--override", action="store_true",
                   help="with --restart: continue with scene parameters or solver options other than the snapshot's "
                        "(the snapshots record the change)")
    r.add_argument("--overwrite", action="store_true",
                   help="remove another run's snapshots from the output folder first (without it, such a folder is "
                        "refused)")
    r.add_argument("--quiet", action="store_true", help="no progress lines")
    sub.add_parser("info", help="Warp version and devices")
    sub.add_parser("scenes", help="the scenes that ship with warpsph, each with its one-line description")
    g = sub.add_parser("render", help="draw a snapshot (PNG) or a run's series (GIF)")
    g.add_argument("path", help="a snapshot .h5 file or a run folder")
    g.add_argument("--field", default="rho", help="rho, p, e, h, mach, speed, vx, vy, div_v, ds, shock, ...")
    g.add_argument("--time", type=float, default=None, help="snapshot nearest to this time (default: last)")
    g.add_argument("--out", default=None, help="PNG path (default: next to the snapshot)")
    g.add_argument("--gif", default=None, metavar="GIF",
                   help="write a GIF of every snapshot instead (a path ending in .mp4: a video, with imageio-ffmpeg)")
    g.add_argument("--clim", default=None, metavar="LO,HI", help="colour range")
    g.add_argument("--all-tags", action="store_true", help="draw ghosts and buffers too")
    g.add_argument("--cmap", default="viridis", help="a matplotlib colour map (default viridis; schlieren: gray)")
    g.add_argument("--log", action="store_true", help="logarithmic colour scale")
    g.add_argument("--window", default=None, metavar="X0,X1,Y0,Y1", help="zoom to this rectangle")
    g.add_argument("--pixels", type=int, default=None, metavar="NX",
                   help="pixels across (default: about 2 per smallest particle spacing, 200 to 2000)")
    g.add_argument("--slice", default=None, metavar="AXIS=VALUE", help="3D: the plane to cut (default: z at the middle)")
    g.add_argument("--project", default=None, metavar="AXIS[:mean]",
                   help="3D: integrate the field along AXIS (x, y or z): its column integral (of rho: the column "
                        "density), or with :mean its mean along the line of sight")
    g.add_argument("--surface", action="store_true",
                   help="3D: the run's body surfaces coloured by the field of the fluid next to them (PyVista)")
    g.add_argument("--radial", action="store_true",
                   help="2D/3D: every particle's value against its distance from the origin, with the scene's exact "
                        "radial solution (Sedov, Noh)")
    g.add_argument("--interp", default="shepard", choices=("shepard", "linear", "plain"),
                   help="kernel interpolation onto the pixels (default shepard: normalised, never overshoots)")
    g.add_argument("--device", default="cpu", help="where the interpolation kernel runs (cpu, cuda)")
    return ap


def _numbers_joined(argv):
    """`--clim -39,14` as `--clim=-39,14`: argparse takes a value that starts with '-' and is no plain number for
    an option, and a colour range or window below zero is common (div v, a window left of the origin)."""
    out = []
    for a in argv:
        number = len(a) > 1 and a[0] == "-" and (a[1].isdigit() or a[1] == ".")
        if out and out[-1] in ("--clim", "--window") and number:
            out[-1] = f"{out[-1]}={a}"
        else:
            out.append(a)
    return out


def main(argv=None):
    argv = _numbers_joined(sys.argv[1:] if argv is None else list(argv))
    from warpsph.errors import WarpsphError
    if len(argv) >= 3 and argv[0] == "run" and not argv[1].startswith("-") and ("-h" in argv or "--help" in argv):
        try:
            return _scene_help(argv[1])
        except WarpsphError as exc:
            print(f"warpsph: error: {exc}", file=sys.stderr)
            return 2
    args = _parser().parse_args(argv)
    from warpsph.mpi import fail_all, world
    comm = None
    try:
        if args.cmd == "info":
            return _info()
        if args.cmd == "scenes":
            return _scenes()
        if args.cmd == "render":
            return _render(args)
        comm = world()
        return _run(args)
    except WarpsphError as exc:
        if comm is not None:
            fail_all(comm, exc)  # every rank stops, none waits in a collective
        print(f"warpsph: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("warpsph: interrupted; snapshots written so far are complete", file=sys.stderr)
        return 130
    except Exception:
        if comm is None:
            raise
        import traceback
        traceback.print_exc()
        fail_all(comm, "the run stopped on the error above", code=1)


def _info():
    import warp as wp
    import warpsph
    warpsph.init_warp()
    print(f"warpsph {warpsph.__version__}")
    print(f"warp {wp.__version__}")
    for d in wp.get_devices():
        print(f"device {d}: {d.name}")
    from warpsph.mpi import library_text
    print(library_text())
    return 0


def _scenes():
    from warpsph.run import scene_summary, shipped_scenes
    ship = shipped_scenes()
    width = max(len(n) for n in ship)
    for name, path in ship.items():
        print(f"{name:<{width}}  {scene_summary(path)}")
    print("\nwarpsph run NAME [-p name=value ...] runs one; warpsph run NAME --help lists its parameters")
    return 0


def _scene_help(scene):
    """A scene's description and its parameters with their defaults."""
    from warpsph.run import load_scene_module, resolve_scene, scene_signature
    path = resolve_scene(scene)
    mod = load_scene_module(path)
    print(f"warpsph run {scene} [-p name=value ...] [options: warpsph run --help]\n")
    print((mod.__doc__ or "").strip() + "\n")
    print("parameters (-p name=value), with their defaults:")
    params = scene_signature(mod)
    width = max((len(n) for n in params), default=0)
    for name, default in params.items():
        shown = ",".join(map(str, default)) if isinstance(default, tuple) else repr(default)
        print(f"  {name:<{width}}  {shown}")
    return 0


def _render(args):
    import warpsph
    from warpsph import render
    from warpsph.errors import WarpsphError
    warpsph.init_warp()
    clim = None
    if args.clim:
        try:
            lo, hi = (float(v) for v in args.clim.split(","))
        except ValueError:
            raise WarpsphError(f"--clim {args.clim!r} must be two numbers LO,HI") from None
        clim = (lo, hi)
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise WarpsphError("rendering needs matplotlib: pip install -e '.[render]'") from None
    window = None
    if args.window:
        try:
            window = tuple(float(v) for v in args.window.split(","))
        except ValueError:
            window = ()
        if len(window) != 4:
            raise WarpsphError(f"--window {args.window!r} must be four numbers X0,X1,Y0,Y1")
    if args.pixels is not None and args.pixels < 2:
        raise WarpsphError(f"--pixels {args.pixels} must be at least 2")
    kw = dict(cmap=args.cmap, window=window, pixels=args.pixels, log=args.log, slice=args.slice, interp=args.interp,
              device=args.device, project=args.project, radial=args.radial)
    if args.surface:
        from warpsph.surface import render_surface
        snap = render.pick(args.path, args.time)
        print(render_surface(snap, args.field, args.out, render.run_scene_of(snap), clim, args.cmap, args.device))
    elif args.gif:
        print(render.render_series(args.path, args.field, args.gif, args.all_tags, clim, **kw))
    else:
        print(render.render(render.pick(args.path, args.time), args.field, args.out, args.all_tags, clim, **kw))
    return 0


def _run(args):
    from warpsph.errors import WarpsphError
    from warpsph.run import build_scene, parse_params, run_scene

    import warpsph
    warpsph.init_warp()  # before the scene is built (its geometry queries start Warp)
    if args.t_end is not None and not args.t_end > 0:
        raise WarpsphError(f"--t-end must be positive, got {args.t_end}")
    if args.output_dt is not None and not args.output_dt > 0:
        raise WarpsphError(f"--output-dt must be positive, got {args.output_dt}")
    params = parse_params(args.param)
    opts = parse_params(args.option, raw=("refine_boxes",)) if args.option else {}
    if args.restart:
        # a restart rebuilds the scene with the snapshot's parameters and solver options; -p and -o change
        # them only with --override
        from warpsph.run import restart_params
        params, snap_opts = restart_params(args.scene, args.restart, params)
        opts = {**snap_opts, **opts}
    else:
        # a scene that takes t_end or output_dt is built with them (it may size itself by t_end, as the
        # shock tube's lattice does), so that a restart, which rebuilds it from the recorded parameters, builds
        # the same scene
        from warpsph.run import load_scene_module, resolve_scene, scene_signature
        sig = scene_signature(load_scene_module(resolve_scene(args.scene)))
        for name, val in (("t_end", args.t_end), ("output_dt", args.output_dt)):
            if val is not None and name in sig:
                params[name] = val
    scene = build_scene(args.scene, params)
    if args.t_end is not None:
        scene.t_end = args.t_end
        scene.params["t_end"] = args.t_end
    if args.output_dt is not None:
        scene.output_dt = args.output_dt
        scene.params["output_dt"] = args.output_dt
    if opts:
        if "refine_boxes" in opts:
            from warpsph.params import parse_boxes
            opts = dict(opts, refine_boxes=parse_boxes(opts["refine_boxes"]))
        scene.options.update(**opts)
        scene.params["solver_options"] = opts  # recorded in every snapshot with the scene's parameters
    out = args.out or (os.path.dirname(os.path.abspath(args.restart)) if args.restart else os.path.join("out", scene.name))
    run_scene(scene, out, device=args.device, precision=args.precision, restart=args.restart,
              dry_run=args.dry_run, progress=not args.quiet, overwrite=args.overwrite, override=args.override)
    return 0


if __name__ == "__main__":
    sys.exit(main())
