"""Running a scene with snapshots: the output folder, restarts, the run record and the closing summary.
(Scene scripts are loaded by warpsph.loader; parameters parsed by warpsph.params.)"""
import json
import math
import os
import re
import sys
import time

import numpy as np

from warpsph import io
from warpsph.errors import WarpsphError
# scene loading and parameter parsing, here for the callers that import them from warpsph.run
from warpsph.loader import (build_scene, load_scene_module, resolve_scene, scene_signature, scene_summary,
                            shipped_scenes)
from warpsph.params import parse_params, parse_value
from warpsph.particles import TAG_BUFFER

__all__ = ["build_scene", "conservation_line", "load_scene_module", "parse_params", "parse_value", "prepare_output",
           "resolve_scene", "restart_differences", "restart_params", "run_files", "run_scene", "scene_signature",
           "scene_summary", "shipped_scenes"]


SNAPSHOT = re.compile(r"^(?P<scene>.+)_(?P<index>\d{5})\.h5$")
PART = re.compile(r"^(?P<scene>.+)_(?P<index>\d{5})\.r\d+\.h5$")  # one rank's part of a snapshot (warpsph.io)


def run_files(out_dir):
    """The files of a run in out_dir: its snapshots and their parts (name -> index each) and the XDMF index and
    run record."""
    if not os.path.isdir(out_dir):
        return {}, {}, []
    names = os.listdir(out_dir)
    snaps = {n: int(m.group("index")) for n in names for m in [SNAPSHOT.match(n)] if m}
    parts = {n: int(m.group("index")) for n in names for m in [PART.match(n)] if m}
    return snaps, parts, [n for n in names if n.endswith(".xdmf") or n == "run.json"]


def prepare_output(out_dir, restart_index=None, overwrite=False):
    """Make out_dir safe to write into: a folder holding another run's snapshots is refused unless overwrite,
    which removes that run's files first; a restart from snapshot k keeps snapshots 0..k and removes the later
    ones (the continuation writes its own), so no stale snapshot outlives the run that wrote it."""
    snaps, parts, xdmf = run_files(out_dir)
    if restart_index is None:
        if (snaps or parts) and not overwrite:
            some = sorted(snaps or parts)[0]
            raise WarpsphError(f"output folder {out_dir!r} holds {len(snaps)} snapshot(s) of another run "
                               f"(e.g. {some}); pass --overwrite to remove them first, or --out another folder")
        stale = list(snaps) + list(parts) + xdmf
    else:
        stale = [n for n, k in list(snaps.items()) + list(parts.items()) if k > restart_index]
    for n in stale:
        try:
            os.remove(os.path.join(out_dir, n))
        except OSError as exc:
            raise WarpsphError(f"could not remove the old run's file {os.path.join(out_dir, n)!r}: "
                               f"{exc.strerror or exc}") from None


# what a restart may change without --override: how far it runs and how often it writes
RESTART_FREE = ("t_end", "output_dt")


def _canon(v):
    return json.loads(json.dumps(v, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o)))


def restart_params(scene_path, snapshot, given):
    """The parameters a restart builds its scene with: the snapshot's, with the ones given on top (a
    given value that differs is refused later, by run_scene, unless override), and the solver options the
    snapshot's run was given."""
    a = io.load(snapshot)["attrs"]
    sig = scene_signature(load_scene_module(resolve_scene(scene_path)))
    base = {k: v for k, v in a.get("params", {}).items() if k in sig}
    base.update(given)
    return base, dict(a.get("params", {}).get("solver_options") or {})


def restart_differences(old, new):
    """{name: (snapshot's value, this run's value)} for the parameters and solver options that differ."""
    old, new = _canon(old or {}), _canon(new or {})
    out = {}
    for k in sorted(set(old) | set(new)):
        if k in RESTART_FREE or k == "overrides":
            continue
        if k == "solver_options":
            o, n = old.get(k) or {}, new.get(k) or {}
            for q in sorted(set(o) | set(n)):
                if o.get(q) != n.get(q):
                    out[f"option {q}"] = (o.get(q), n.get(q))
        elif old.get(k) != new.get(k):
            out[k] = (old.get(k), new.get(k))
    return out


def _out_of_memory(exc, scene, when):
    """An allocation that failed (Warp's "Failed to allocate", numpy's MemoryError) as a clean error; any
    other RuntimeError goes on as it is."""
    msg = str(exc)
    if not (isinstance(exc, MemoryError) or msg.startswith("Failed to allocate")):
        raise exc
    n = len(scene.particles["m"])
    raise WarpsphError(f"out of memory {when}: {msg or 'MemoryError'} ({n} particles at the start); use fewer "
                       f"particles, --precision float32, or a device with more memory") from None


def conservation_line(scene, before, after):
    """The fluid's mass, momentum and energy change over the run, relative, or why a total is not conserved."""
    def rel(a, b, scale):
        return abs(b - a) / max(abs(scale), 1e-300)
    fluxes = [w for w, on in (("open boundaries", scene.open is not None), ("driven layers", scene.driven is not None))
              if on]
    if fluxes:
        return (f"conservation: not a closed system ({', '.join(fluxes)}: the totals change by the flux through "
                f"them); mass {before['mass']:.6g} -> {after['mass']:.6g}")
    dm = rel(before["mass"], after["mass"], before["mass"])
    de = rel(before["energy"], after["energy"], before["energy"])
    parts = [f"mass {dm:.1e}", f"energy {de:.1e}"]
    buffered = bool(np.any(np.asarray(scene.particles.get("tag", [0])) == TAG_BUFFER))
    if buffered:
        parts = parts[:1]
        note = " (momentum and energy not counted: the frozen buffers at the ends stand for the rest of an " \
               "infinite domain, whose pressure does work on the fluid)"
    elif scene.walls is None:
        # |P0|, or sqrt(M E) (the momentum of the whole mass at the energy's speed) where the fluid is at rest
        scale = max(float(np.linalg.norm(before["momentum"])), math.sqrt(max(before["mass"] * before["energy"], 0.0)),
                    1e-300)
        parts.insert(1, f"momentum {float(np.linalg.norm(after['momentum'] - before['momentum'])) / scale:.1e}")
        note = ""
    else:
        note = " (walls exchange momentum with the fluid: not counted)"
    return "conservation: relative change of the fluid's totals: " + ", ".join(parts) + note


def run_scene(scene, out_dir, device=None, precision=None, restart=None, dry_run=False, progress=True,
              stream=None, overwrite=False, override=False):
    from warpsph.solver import Solver, progress_printer

    stream = sys.stderr if stream is None else stream  # looked up per call: the stream of the moment

    from warpsph import domains
    from warpsph.estimate import check_fits, describe, estimate, plainly_fits
    from warpsph.mpi import rank_device, world
    from warpsph.solver import resolve_device

    comm = world()  # several ranks (mpirun): rank 0 writes the outputs and the lines
    lead = comm is None or comm.rank == 0
    if not lead:
        stream, progress = open(os.devnull, "w"), False
        if dry_run:
            return None
    dev = resolve_device(rank_device(device, comm))
    # on several ranks each holds its part: the one-device size check does not apply
    if dry_run or (comm is None and not plainly_fits(scene, dev)):
        try:
            est = estimate(scene, dev, precision)  # built on small subsets of the particles, on the CPU
        except (RuntimeError, MemoryError) as exc:
            _out_of_memory(exc, scene, "estimating the run's size")
        if dry_run:
            sol = est["solver"]
            if comm is not None:
                # the stage list a rank runs, with its halo stages (built as a rank builds it)
                from warpsph.stages import evaluation_stages
                sol.comm = comm
                sol.evaluation = evaluation_stages(sol)
            print(sol.describe(particles=est["n"], device=dev))
            if comm is not None:
                print(f"ranks      {comm.size} (the particles cut along a Morton curve; the memory and time below "
                      f"are one process's)")
            print("\n".join(describe(est, dev)))
            return sol
        check_fits(est, dev)
    try:
        if comm is not None:
            scene.validate()  # whole, on every rank: a rank's part may hold no ghosts
            local, dec = domains.split_scene(scene, comm)
            solver = Solver(local, device=dev, precision=precision, comm=comm, decomposition=dec)
        else:
            solver = Solver(scene, device=dev, precision=precision)
    except (RuntimeError, MemoryError) as exc:
        _out_of_memory(exc, scene, "setting the solver up")
    if lead:
        io.ensure_writable(out_dir)
    times = scene.output_times()
    entries = []
    index = 0
    if restart is not None:
        # on several ranks the attributes first; each rank then reads the parts it needs (domains.read_local_snapshot)
        snap = io.load(restart) if comm is None else None
        a = snap["attrs"] if comm is None else io.load_attrs(restart)
        if a.get("scene") != scene.name:
            raise WarpsphError(f"restart file {restart!r} belongs to scene {a.get('scene')!r}, not {scene.name!r}")
        if int(a.get("dim", -1)) != scene.dim:
            raise WarpsphError(f"restart file {restart!r} has dim {a.get('dim')}, the scene has {scene.dim}")
        diff = restart_differences(a.get("params"), scene.params)
        if diff:
            text = "; ".join(f"{k}: {o!r} in the snapshot, {n!r} now" for k, (o, n) in diff.items())
            if not override:
                raise WarpsphError(f"restart from {restart!r} with other parameters than the snapshot's ({text}); "
                                   f"pass --override to continue with the new ones")
            prev = dict(_canon(a.get("params", {})).get("overrides", {}))
            prev.update({f"step {int(a['step'])}: {k}": [o, n] for k, (o, n) in diff.items()})
            scene.params["overrides"] = prev  # recorded in every later snapshot and in run.json
        if a.get("integrator") == "rk2" and solver.kdk:
            # an "auto" run that had left the leapfrog goes on with TVD-RK2
            solver.use_rk2()
            solver.fallback = (int(a.get("fallback_step", a["step"])), float(a["time"]), "before the restart")
        solver.restore(domains.read_local_snapshot(solver, restart, a) if comm is not None else snap, a)
        # keep the series: previous snapshots of this run that exist on disk
        m = SNAPSHOT.match(os.path.basename(restart))
        index = int(m.group("index")) + 1 if m else 1
        if not lead:
            pass
        elif os.path.abspath(os.path.dirname(restart)) == os.path.abspath(out_dir):
            prepare_output(out_dir, restart_index=index - 1)
        else:
            prepare_output(out_dir, overwrite=overwrite)
        if comm is not None:
            comm.barrier()  # rank 0 has cleared the folder
        for k in range(index):
            pth = io.snapshot_path(out_dir, scene.name, k)
            if os.path.exists(pth):
                t_k, n_k, parts_k = io.snapshot_info(pth)  # attributes and shapes only
                entries.append((os.path.basename(pth), t_k, n_k, parts_k))
        times = [t for t in times if t > a["time"] * (1 + 1e-12)]
    else:
        if lead:
            prepare_output(out_dir, overwrite=overwrite)
        if comm is not None:
            comm.barrier()  # rank 0 has cleared the folder
        if progress:
            stream.write("initialising: density and h of the initial particles (the first run of a scene compiles "
                         "its kernels, a few seconds)\n")
            stream.flush()
        solver.initialise()
        _write(solver, scene, out_dir, index, entries)
        index += 1
    cb = progress_printer(stream) if progress else None
    tot0, ps0, steps0 = solver.totals(), solver.stats.get("particle_steps", 0), solver.step_count
    t0 = time.time()
    _run_record(solver, scene, out_dir, "running", 0.0, restart)
    try:
        for t_out in times:
            solver.advance_to(t_out, progress=cb)
            _write(solver, scene, out_dir, index, entries)
            index += 1
    except WarpsphError as exc:
        _run_record(solver, scene, out_dir, "failed", time.time() - t0, restart, str(exc))
        raise
    except (RuntimeError, MemoryError) as exc:
        _run_record(solver, scene, out_dir, "failed", time.time() - t0, restart, str(exc))
        _out_of_memory(exc, scene, f"at step {solver.step_count}, t = {solver.time:.6g} (the snapshots written "
                                   f"before are complete)")
    except KeyboardInterrupt:
        _run_record(solver, scene, out_dir, "interrupted", time.time() - t0, restart)
        raise
    wall = time.time() - t0
    _run_record(solver, scene, out_dir, "completed", wall, restart)
    if cb is not None:
        cb(solver, force=True)
    rate = (solver.stats.get("particle_steps", 0) - ps0) / max(wall, 1e-9)
    stream.write(f"done: {solver.step_count - steps0} steps, {wall:.1f} s wall, {rate:.3g} particle-steps/s, "
                 f"{len(entries)} snapshots in {out_dir}\n")
    stream.write(conservation_line(scene, tot0, solver.totals()) + "\n")
    st = solver.stats
    if solver.fallback is not None:
        what = "; ".join(f"step {f} ({why}), redone from step {r}" for f, r, why in solver.fallback_log) or \
            "before the restart"
        stream.write(f"integrator: {len(solver.fallback_log)} fallback(s) of the leapfrog: {what}; TVD-RK2 from step "
                     f"{solver.fallback[0]}, t = {solver.fallback[1]:.6g} on\n")
    else:
        stream.write(f"integrator: {solver.integrator_text()}, no fallback\n")
    if st.get("penetrations"):
        stream.write(f"warning: {st['penetrations']} particle-evaluations found a fluid particle inside a body "
                     f"(wall projections: {st.get('wall_projections', 0)})\n")
    if "splits" in st:
        stream.write(f"adaptivity: {st['splits']} splits, {st['merges']} merges; {solver.particle_count} particles\n")
    if solver.comm is not None:
        c = solver.comm
        stream.write(f"ranks: {c.size}; imbalance {solver.imbalance:.3f} (largest rank over the mean), "
                     f"{st.get('recuts', 0)} re-cut(s); halo of rank 0 up to {c.stats['halo']} particles, "
                     f"{c.stats['exchange_s']:.2f} s of its wall time in {c.stats['exchanges']} exchanges and "
                     f"{c.stats['plan_s']:.2f} s planning them\n")
    if "inflow" in st:
        stream.write(f"open boundaries: {st['inflow']} particles in, {st['outflow']} out\n")
    if solver.stats["h_unconverged"]:
        stream.write(f"warning: smoothing length did not converge for {solver.stats['h_unconverged']} "
                     f"particle-evaluations (h_iterations = {solver.opts.h_iterations})\n")
    return solver


def _run_record(solver, scene, out_dir, status, wall, restart, message=""):
    """OUT/run.json: what made this folder (the command line, scene parameters and solver options, version,
    device) and how the run stands (status, time, steps, wall time, the integrator's fallbacks), rewritten
    atomically at the start and the end of a run."""
    from dataclasses import asdict

    from warpsph import __version__
    if solver.comm is not None and solver.comm.rank != 0:
        return
    rec = {"status": status, "command": " ".join(sys.argv), "scene": scene.name, "params": scene.params,
           "options": asdict(solver.opts), "version": __version__, "device": str(solver.device),
           "precision": solver.opts.precision, "restart": restart, "time": solver.time, "t_end": scene.t_end,
           "steps": solver.step_count, "wall_s": round(wall, 3), "particles": solver.particle_count,
           "ranks": solver.comm.size if solver.comm is not None else 1,
           "fallbacks": [{"failed_step": f, "redone_from": r, "reason": why} for f, r, why in solver.fallback_log],
           "message": message}
    path = os.path.join(out_dir, "run.json")
    with open(path + ".part", "w") as f:
        json.dump(rec, f, indent=1, default=str)
    os.replace(path + ".part", path)


def _write(solver, scene, out_dir, index, entries):
    """The snapshot of now. On several ranks each rank writes its own particles (a part) and rank 0 the index
    that names the parts (warpsph.io), after every part is in place; a snapshot restarts on any number of
    ranks."""
    path = io.snapshot_path(out_dir, scene.name, index)
    data = solver.state_numpy()
    attrs = io.snapshot_attrs(solver, scene.params)  # on every rank: it reduces the next dt over them
    parts = None
    comm = solver.comm
    if comm is not None:
        attrs["ranks"] = comm.size
        mine = io.part_path(path, comm.rank)
        io.write_snapshot(mine, data, dict(attrs, rank=comm.rank))
        got = comm.gather((os.path.basename(mine), len(data["m"])))  # collective: on every rank
        parts = [list(q) for q in got] if comm.rank == 0 else None
        comm.barrier()  # every part is written
        if comm.rank != 0:
            entries.append((os.path.basename(path), solver.time, solver.particle_count))
            return path
        attrs["parts"] = parts
        data = None
    entries.append((os.path.basename(path), solver.time, solver.particle_count, parts))
    io.write_snapshot(path, data, attrs)
    io.write_xdmf(out_dir, scene.name, entries, scene.dim, solver.opts.precision)
    return path
