"""Time against error, side by side: warpsph and its peers on Sod 1D and Sedov 2D, on the same machine in one go.

  python -m benchmarks.pareto run [--sod 100,...,3200] [--sedov 56,80,113,160] [--pysph PYTHON] [--wire WIRE]
                                  [--ranks R] [--peer-max-sod NX] [--wire-max-sod NX] [--device cpu] [--out DIR]
  python -m benchmarks.pareto report DIR [--record]

Each problem is written once, by warpsph's scene (`scenes/shock_tube.py` with Sod's states; `scenes/sedov.py`, the
free disc, gamma 5/3, t = 0.1), and every code runs the identical initial particles:
- `warpsph`: this project on DEVICE (on the CPU, one Warp thread), its defaults; with `--ranks R` Sedov also on R
  MPI ranks (`mpiexec -n R warpsph run ...`; the wall time is its run.json's, which includes about a second of
  set-up and kernel loading);
- `pysph`, `pysph-omp`: PySPH 1.0b2's MAGMA2 (`benchmarks/peers/pysph_run.py`, in the venv of PYTHON, built as in
  benchmarks/peers/README.md), serial and with OpenMP on every core (OMP_NUM_THREADS = the machine's cores). Sod
  as PySPH's own example sets it, with its fixed dt scaled with the spacing (that example's dt = 1e-4 at 1280
  particles per unit length: the same Courant number at every nx); Sedov as its own example sets it (ndes 40,
  reconstruction order 0: with order 2 its run on this disc ends in NaN positions at every n tried) with MAGMA2's
  adaptive dt.
- `wire-compsph`: wi-re/warpSPH 0.6.0 (PyPI `warpsph`, in a venv of its own: its import name is ours; WIRE is its
  `warpsph-run`), Sod only: its own `sod` case (CompSPH, its defaults: B7 kernel, RK2, adaptive dt at CFL 0.3,
  float64 here) with Sod's states, gamma 1.4 and t = 0.2 on its periodic, mirrored tube [-1, 1], whose half x > 0
  is ours (interface at 0.5; its nx counts the left state's particles over length 2, so it is twice ours).
  Its wall time is its own "in the loop" figure, after a warm-up run that compiled its kernels; its error is
  taken at its last state's time (0.1998 for t = 0.2).

The error of Sod is L1(rho), the particle mean over [0.1, 0.9] (`benchmarks.common.tube_errors`); of Sedov the
binned peak density's shortfall, 1 - peak / peak_exact, with bins of one spacing (`benchmarks.common.blast_metrics`;
peak_exact = 4). Wall time is the time stepping alone for every code (warpsph's `advance_to` after a warm-up run
that compiled the kernels; PySPH's `solve`, without its set-up and compilation). The report interpolates, in
log-log between neighbouring resolutions, the wall time each code needs to reach L1(rho) = 5e-3 on Sod and a peak
within 25 % of exact on Sedov, and draws error against wall time (DIR/pareto.png; with --record,
docs/gallery/pareto.png, the README's figure). `run` appends to DIR/cases.jsonl, so codes and resolutions can
come in parts (a GPU's rows later).
"""
import json
import os
import re
import shutil
import subprocess
import tempfile

import numpy as np

from benchmarks.common import ROOT, SCENES, append_case, blast_metrics, build_scene, card, load_cases, record_study, \
    run_case, study_args, tube_errors

PEER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "peers", "pysph_run.py")
LEVELS = {"sod": 5e-3, "sedov": 0.25}
WHAT = {"sod": "L1(rho) over [0.1, 0.9]", "sedov": "1 - binned peak rho / 4"}
PYSPH_DT_NX = (1e-4, 1280)  # PySPH's sod_shocktube example: dt 1e-4 at dx = 0.5 / 640


def scene_of(problem, res):
    return ("shock_tube.py", {"nx": res}) if problem == "sod" else ("sedov.py", {"n": res})


def error(problem, sc, d, t, res):
    if problem == "sod":
        return tube_errors(sc, d, t)["rho"]
    peak = blast_metrics(sc, d, t, 1.0 / res)["peak_rho"]
    exact = (sc.gamma + 1.0) / (sc.gamma - 1.0)
    return 1.0 - peak / exact


def ours(problem, res, device):
    f, prm = scene_of(problem, res)
    r = run_case(f, prm, device=device)
    sc = r["scene"]
    err = error(problem, sc, r["data"], r["t"], res) if r["completed"] else None
    P = sc.particles
    dim = 1 if problem == "sod" else 2
    p = P["p"] if "p" in P else (sc.gamma - 1.0) * np.asarray(P["rho"]) * np.asarray(P["e"])
    setup = {"x": P["x"][:, :dim], "m": P["m"], "rho": P["rho"], "v": P["v"][:, :dim], "p": p,
             "gamma": sc.gamma, "t_start": sc.t_start, "t_end": sc.t_end}
    if problem == "sod":
        setup.update(kind="tube", x0=0.5, left=np.array([1.0, 0.0, 1.0]), right=np.array([0.125, 0.0, 0.1]),
                     dt=PYSPH_DT_NX[0] * PYSPH_DT_NX[1] / res)
    else:
        setup.update(kind="blast", dt=1e-6, reconstruction=0)  # PySPH's own Sedov example; order 2 blows up here
    row = {"problem": problem, "res": res, "code": f"warpsph-{device.split(':')[0]}", "N": r["N"], "steps": r["steps"],
           "wall": r["wall"], "completed": r["completed"], "error": err, "card": card(r["solver"].device)}
    return row, setup, sc


def peer(python, problem, res, setup, sc, out, openmp):
    code = "pysph-omp" if openmp else "pysph"
    tag = f"{code}_{problem}_{res}"
    npz, res_json = os.path.join(out, f"setup_{problem}_{res}.npz"), os.path.join(out, f"{tag}.json")
    np.savez(npz, **setup)
    env = dict(os.environ, OMP_NUM_THREADS=str(os.cpu_count() if openmp else 1))
    done = subprocess.run([python, PEER, npz, res_json] + (["--openmp"] if openmp else []), capture_output=True,
                          text=True, env=env)
    row = {"problem": problem, "res": res, "code": code, "completed": False, "error": None,
           "card": f"CPU, {env['OMP_NUM_THREADS']} thread(s) ({card('cpu').split('(')[-1]}"}
    if done.returncode != 0 or not os.path.exists(res_json):
        row["message"] = " / ".join((done.stderr or done.stdout).strip().splitlines()[-3:])
        return row
    r = json.load(open(res_json))
    d = dict(np.load(os.path.join(out, f"{tag}.npz")))
    d["tag"] = np.zeros(len(d["m"]), dtype=np.int32)
    if r["finite"]:
        row.update(completed=True, error=error(problem, sc, d, r["t"], res))
    row.update(N=r["N"], steps=r["steps"], wall=r["wall"])
    return row


def wire_sod(wire, res, sc, warm=False):
    """wi-re/warpSPH's own Sod case at our nx = res; returns a row (its final state measured by tube_errors)."""
    import h5py

    root = tempfile.mkdtemp(prefix="wire_")
    cmd = [wire, "sod", "--nx", str(2 * res), "--tLimit", "0.002" if warm else "0.2", "--precision", "float64",
           "--gamma", "1.4", "--samplingRatio", "8", "--left_rho", "1", "--left_pressure", "1", "--right_rho", "0.125",
           "--right_pressure", "0.1", "--store", "--storeInterval", "100000000", "--exportRoot", root]
    done = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, WARPSPH_EXPORT_TIMESTAMP="0"))
    row = {"problem": "sod", "res": res, "code": "wire-compsph", "completed": False, "error": None,
           "card": f"CPU, PyTorch's own threads ({card('cpu').split('(')[-1]}"}
    final = os.path.join(root, "01-sodShockTube", "trajectory", "finalState.h5")
    loop = re.search(r"\|\s*(?:(\d+)m\s+)?([\d.]+)\s*(ms|s) in the loop", done.stdout)  # "1m 28s", "47.45s"
    steps = re.search(r"steps\s+([\d,]+)\s*\|", done.stdout)  # it prints 1,316
    if done.returncode != 0 or not os.path.exists(final) or not loop:
        row["message"] = " / ".join((done.stderr or done.stdout).strip().splitlines()[-3:])
        return row
    with h5py.File(final) as f:
        st = f["state"]
        d = {"x": st["positions"][()].reshape(-1, 1), "v": st["velocities"][()].reshape(-1, 1),
             "rho": st["densities"][()], "p": st["pressures"][()], "m": st["masses"][()]}
        t = float(f.attrs["time"])
    shutil.rmtree(root, ignore_errors=True)
    d["tag"] = np.zeros(len(d["m"]), dtype=np.int32)
    blew = "velocity alarm raised" in done.stdout  # its own watch: |v| past 100 x the initial sound speed
    ok = bool(np.all(np.isfinite(d["rho"])) and np.all(np.isfinite(d["x"]))) and not blew
    if not ok:
        row["message"] = "blew up (its velocity alarm: |v| past 100 x the initial sound speed)"
    row.update(completed=ok, error=tube_errors(sc, d, t)["rho"] if ok else None, N=len(d["m"]), t=t,
               steps=int(steps.group(1).replace(",", "")) if steps else None,
               wall=60.0 * float(loop.group(1) or 0) + float(loop.group(2)) * (1e-3 if loop.group(3) == "ms" else 1.0))
    return row


def ours_ranks(problem, res, ranks):
    """warpsph on `ranks` MPI processes (one Warp thread each) through its command line; the wall time is its
    run.json's, which includes the set-up (small beside these runs' stepping)."""
    import sys
    from warpsph import io
    f, prm = scene_of(problem, res)
    out = tempfile.mkdtemp(prefix="pareto_ranks_")
    cmd = [os.path.join(os.path.dirname(sys.executable), "mpiexec"), "-n", str(ranks), sys.executable, "-m",
           "warpsph", "run", os.path.join(SCENES, f)] + [a for k, v in prm.items() for a in ("-p", f"{k}={v}")] + \
        ["--device", "cpu", "--out", out, "--quiet", "--overwrite"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    row = {"problem": problem, "res": res, "code": f"warpsph-cpu-{ranks}ranks", "completed": False, "error": None,
           "card": f"CPU, {ranks} MPI ranks of one Warp thread ({card('cpu').split('(')[-1]}"}
    info = os.path.join(out, "run.json")
    if done.returncode != 0 or not os.path.exists(info):
        row["message"] = " / ".join((done.stderr or done.stdout).strip().splitlines()[-3:])
        return row
    rec = json.load(open(info))
    sc = build_scene(os.path.join(SCENES, f), dict(prm))
    snaps = sorted(n for n in os.listdir(out) if n.endswith(".h5") and ".r" not in n)
    d = io.load(os.path.join(out, snaps[-1]))
    shutil.rmtree(out, ignore_errors=True)
    row.update(completed=rec["status"] == "completed", error=error(problem, sc, d, rec["time"], res),
               N=rec["particles"], steps=rec["steps"], wall=rec["wall_s"])
    return row


def time_to(rows, level):
    """Wall time at which the error first reaches `level`, interpolated in log-log between resolutions; with a
    note when it is reached at the coarsest (an upper bound) or not at all."""
    pts = sorted((c["res"], c["wall"], c["error"]) for c in rows if c["completed"] and c["error"] is not None)
    for k, (res, wall, err) in enumerate(pts):
        if err <= level:
            if k == 0:
                return wall, f"<= {wall:.3g} s (reached at the coarsest, {res})"
            _, w0, e0 = pts[k - 1]
            if e0 <= 0 or err <= 0:
                return wall, f"{wall:.3g} s"
            f = (np.log(level) - np.log(e0)) / (np.log(err) - np.log(e0))
            w = float(np.exp(np.log(w0) + f * (np.log(wall) - np.log(w0))))
            return w, f"{w:.3g} s"
    if not pts:
        return None, "no completed run"
    return None, f"not reached (best {min(p[2] for p in pts):.3g} at {pts[-1][0]})"


def figure(cases, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    codes_all = sorted({c["code"] for c in cases})
    colour = {code: f"C{k}" for k, code in enumerate(codes_all)}  # one colour per code in both panels
    for ax, problem in zip(axes, ("sod", "sedov")):
        codes = sorted({c["code"] for c in cases if c["problem"] == problem})
        for code in codes:
            pts = sorted((c["res"], c["wall"], c["error"]) for c in cases if c["problem"] == problem and
                         c["code"] == code and c["completed"] and c["error"] is not None and c["error"] > 0)
            if pts:
                ax.loglog([p[1] for p in pts], [p[2] for p in pts], "o-", label=code, color=colour[code])
                for res, w, e in pts:
                    ax.annotate(str(res), (w, e), textcoords="offset points", xytext=(3, 3), fontsize=7)
        ax.axhline(LEVELS[problem], color="grey", lw=0.8, ls="--")
        ax.set_xlabel("wall time of the time stepping [s]")
        ax.set_ylabel(WHAT[problem])
        ax.set_title("Sod 1D (labels: nx)" if problem == "sod" else "Sedov 2D, t = 0.1 (labels: n)", fontsize=10)
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def table(cases):
    lines = ["| problem | code | resolutions: error (wall s) | wall time to the level |", "|---|---|---|---|"]
    for problem in ("sod", "sedov"):
        for code in sorted({c["code"] for c in cases if c["problem"] == problem}):
            rows = sorted((c for c in cases if c["problem"] == problem and c["code"] == code), key=lambda c: c["res"])
            pts = ", ".join(f"{c['res']}: {c['error']:.3g} ({c['wall']:.3g})" if c["completed"] else
                            f"{c['res']}: failed" for c in rows)
            _, txt = time_to(rows, LEVELS[problem])
            lines.append(f"| {problem} ({WHAT[problem]} <= {LEVELS[problem]:g}) | {code} | {pts} | {txt} |")
    return "\n".join(lines)


def main(argv=None):
    def args(r):
        r.add_argument("--sod", default="100,200,400,800,1600,3200")
        r.add_argument("--sedov", default="56,80,113,160")
        r.add_argument("--pysph", default=None, help="python of a PySPH 1.0b2 venv: run its MAGMA2 on each set-up")
        r.add_argument("--ranks", type=int, default=0, help="also run warpsph on this many MPI ranks (mpi4py)")
        r.add_argument("--wire", default=None, help="warpsph-run of a wi-re/warpSPH venv: run its Sod case too")
        r.add_argument("--peer-max-sod", type=int, default=3200, help="largest Sod nx PySPH runs")
        r.add_argument("--wire-max-sod", type=int, default=1600,
                       help="largest Sod nx wi-re/warpSPH runs (on the CPU its 1600 takes minutes, 3200 half an hour)")

    a = study_args(__doc__, "pareto", args, argv)
    if a.cmd == "run":
        os.makedirs(a.out, exist_ok=True)
        _, _, sc0 = ours("sod", 100, a.device)  # warm-up: the kernels compile here, not in the first timed run
        if a.wire:
            wire_sod(a.wire, 100, sc0, warm=True)
        for problem in ("sod", "sedov"):
            for res in (int(s) for s in getattr(a, problem).split(",") if s):
                row, setup, sc = ours(problem, res, a.device)
                append_case(a.out, row)
                print(json.dumps(row), flush=True)
                if a.ranks > 1 and problem == "sedov":  # a 1D tube of a few thousand particles gains nothing
                    row = ours_ranks(problem, res, a.ranks)
                    append_case(a.out, row)
                    print(json.dumps(row), flush=True)
                if a.wire and problem == "sod" and res <= a.wire_max_sod:
                    row = wire_sod(a.wire, res, sc)
                    append_case(a.out, row)
                    print(json.dumps(row), flush=True)
                if a.pysph and (problem != "sod" or res <= a.peer_max_sod):
                    for omp in (False, True):
                        row = peer(a.pysph, problem, res, setup, sc, a.out, omp)
                        append_case(a.out, row)
                        print(json.dumps(row), flush=True)
        return 0
    cases = load_cases(a.dir)
    text = table(cases)
    print(text)
    png = os.path.join(ROOT, "docs", "gallery", "pareto.png") if a.record else os.path.join(a.dir, "pareto.png")
    figure(cases, png)
    if a.record:
        record_study("pareto", "Time against error: warpsph, PySPH and wi-re/warpSPH (benchmarks/pareto.py)",
                     "python -m benchmarks.pareto run --ranks 2 --pysph ../pysph-venv/bin/python "
                     "--wire ../wire-venv/bin/warpsph-run", cases,
                     text + "\n\n![pareto](../../docs/gallery/pareto.png)",
                     note=" (wall time of the time stepping; errors as in the module's docstring)")
    return 0


if __name__ == "__main__":
    import sys
    sys.exit(main())
