"""Runs on several ranks (mpirun): strong and weak scaling, the time in halo exchange, and the answer against one
process.

  python -m benchmarks.mpi_scaling run [--ranks 1,2] [--strong 100,200] [--weak 100] [--t-end 0.02]
                                       [--device cpu] [--out DIR]
  python -m benchmarks.mpi_scaling report DIR [--record]

Each case runs `warpsph run sedov -p n=N` (2D, the disc of 0.785 N^2 particles) as a user does, one rank
without mpirun and R ranks with `mpiexec -n R`, and reads the closing summary: steps, wall time, rank 0's
halo and its time in exchanges. Strong scaling keeps N; weak scaling grows N with sqrt(R), so every rank holds
about the one-rank count. The R-rank final state is compared with the one-rank run of the same N, by id.
"""
import os
import re
import shutil
import subprocess
import sys

import numpy as np

from benchmarks.common import append_case, card, load_cases, record_study, study_args

DONE = re.compile(r"done: (\d+) steps, ([\d.]+) s wall")
RANKS = re.compile(r"ranks: (\d+); imbalance ([\d.]+).*?(\d+) re-cut.*halo of rank 0 up to (\d+) particles, "
                   r"([\d.]+) s of its wall time in (\d+) exchanges(?: and ([\d.]+) s planning them)?")


def add_run_args(r):
    r.add_argument("--ranks", default="1,2")
    r.add_argument("--strong", default="100,200", help="sedov n for the strong-scaling cases")
    r.add_argument("--weak", default="100", help="sedov n of one rank for the weak-scaling cases")
    r.add_argument("--t-end", type=float, default=0.02)


def run_one(n, ranks, t_end, device, out):
    mpiexec = shutil.which("mpiexec") or shutil.which("mpirun")
    cmd = ([mpiexec, "-n", str(ranks)] if ranks > 1 else []) + [
        sys.executable, "-m", "warpsph", "run", "sedov", "-p", f"n={n}", "--t-end", str(t_end), "--device", device,
        "--out", out, "--overwrite", "--quiet"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{r.stderr[-2000:]}")
    steps, wall = DONE.search(r.stderr).groups()
    case = {"n": n, "ranks": ranks, "t_end": t_end, "steps": int(steps), "wall": float(wall), "out": out}
    m = RANKS.search(r.stderr)
    if m:
        case.update(imbalance=float(m.group(2)), recuts=int(m.group(3)), halo=int(m.group(4)),
                    exchange_s=float(m.group(5)), exchanges=int(m.group(6)))
        if m.group(7):
            case["plan_s"] = float(m.group(7))
    from warpsph import io
    d = io.load(last_snapshot(out))
    case["N"] = len(d["m"])
    return case


def last_snapshot(folder):
    """The last snapshot of a run's folder (its index file on several ranks, not a rank's part)."""
    from warpsph.run import SNAPSHOT
    return os.path.join(folder, sorted(f for f in os.listdir(folder) if SNAPSHOT.match(f))[-1])


def compare(a_dir, b_dir):
    from warpsph import io

    def last(p):
        d = io.load(last_snapshot(p))
        o = np.argsort(d["id"])
        return {k: np.asarray(d[k])[o] for k in ("id", "x", "v", "rho", "e", "p")}
    a, b = last(a_dir), last(b_dir)
    if not np.array_equal(a["id"], b["id"]):
        return float("inf")
    return max(float(np.max(np.abs(a[k] - b[k])) / np.max(np.abs(a[k]))) for k in ("x", "v", "rho", "e", "p"))


def main(argv=None):
    a = study_args(__doc__, "mpi_scaling", add_run_args, argv)
    if a.cmd == "run":
        ranks = [int(r) for r in a.ranks.split(",")]
        todo = [("strong", int(n), r) for n in a.strong.split(",") if n for r in ranks]
        todo += [("weak", int(round(int(n) * np.sqrt(r))), r) for n in a.weak.split(",") if n for r in ranks]
        done = {}
        for kind, n, r in todo:
            if (n, r) not in done:
                out = os.path.join(a.out, f"sedov_n{n}_r{r}")
                c = run_one(n, r, a.t_end, a.device, out)
                c["card"] = card(a.device)
                done[(n, r)] = c
            c = dict(done[(n, r)], kind=kind)
            one = done.get((n, 1))
            if r > 1 and one is None:
                one = done[(n, 1)] = run_one(n, 1, a.t_end, a.device, os.path.join(a.out, f"sedov_n{n}_r1"))
            c["diff"] = compare(one["out"], c["out"]) if r > 1 else 0.0
            append_case(a.out, c)
            print(c, flush=True)
        return 0
    cases = load_cases(a.dir)
    rows = ["| scaling | sedov n | t_end | particles | ranks | steps | wall s | per step ms | speed-up | efficiency | "
            "halo / own (rank 0) | exchange + plan share of wall (rank 0) | re-cuts | diff vs 1 rank |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    base = {}
    for c in cases:
        if c["ranks"] == 1:
            base[(c["kind"], c["n"], c["t_end"])] = c
    weak1 = {c["t_end"]: c for c in cases if c["kind"] == "weak" and c["ranks"] == 1}
    for c in sorted(cases, key=lambda c: (c["kind"], c["t_end"], c["n"] if c["kind"] == "strong" else 0, c["ranks"])):
        per = 1e3 * c["wall"] / max(c["steps"], 1)
        if c["kind"] == "strong":
            b = base.get(("strong", c["n"], c["t_end"]))
            sp = b["wall"] / c["wall"] if b else float("nan")
            eff = sp / c["ranks"]
        else:
            b = weak1.get(c["t_end"])
            # per particle-step: the one-rank time per particle-step over this one's, times the ranks
            sp = float("nan")
            eff = (b["wall"] / (b["steps"] * b["N"])) / (c["wall"] / (c["steps"] * c["N"]) * c["ranks"]) if b else float("nan")
        own = c["N"] / c["ranks"]
        halo = f"{c['halo'] / own:.3f}" if "halo" in c else "-"
        ex = f"{c['exchange_s'] / c['wall']:.3f}" if "exchange_s" in c else "-"
        if "plan_s" in c:
            ex += f" + {c['plan_s'] / c['wall']:.3f}"
        rows.append(f"| {c['kind']} | {c['n']} | {c['t_end']:g} | {c['N']} | {c['ranks']} | {c['steps']} | {c['wall']:.1f} | {per:.1f} | "
                    f"{sp:.2f} | {eff:.2f} | {halo} | {ex} | {c.get('recuts', 0)} | {c['diff']:.1e} |")
    text = "\n".join(rows)
    print(text)
    if a.record:
        record_study("mpi_scaling", "Runs on several ranks: scaling, halo exchange, the answer against one rank "
                     "(benchmarks/mpi_scaling.py)",
                     "python -m benchmarks.mpi_scaling run --ranks R --strong N --weak N --t-end T", cases, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
