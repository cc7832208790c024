"""Snapshots: one HDF5 file per output time plus an XDMF index that ParaView opens as a series.

File layout (OUT/<scene>_<5-digit index>.h5):
  attributes  time, step, dim, gamma, scene, params (JSON of every scene parameter), version,
              dt, dt_prev, dt_next, last_reorder, chunk_cap, last_adapt, last_refill, next_id (what a restart
              needs to continue bit for bit)
  particles/  x, v (N x dim), m, rho, p, e, h, id, tag, and alpha, cs, div_v, shock, ds,
              entropy_prev (the dissipation switch's memory), and with the leapfrog integrator acc
              and dedt (the rates its next opening kick uses)
Writes go to a temporary name in the same folder and are renamed into place, so a killed run
never leaves a half-written file under a final name.

On several ranks each rank writes its own particles, OUT/<scene>_<index>.r<rank>.h5 (a `particles/` group as
above), and rank 0 then writes OUT/<scene>_<index>.h5 with the attributes and `parts`, the JSON list of
[part file, particle count]; no rank holds the whole state. `load` joins the parts in id order, so a
snapshot reads the same whatever number of ranks wrote it (and restarts on any number). The XDMF names the
parts of each time as one spatial collection.
"""
import json
import os

import h5py
import numpy as np

from warpsph import __version__
from warpsph.errors import WarpsphError

CORE_FIELDS = ("x", "v", "m", "rho", "p", "e", "h", "id", "tag")
EXTRA_FIELDS = ("alpha", "cs", "div_v", "shock", "ds", "entropy_prev", "wn", "wd", "vol", "acc", "dedt")


def snapshot_path(out_dir, scene_name, index):
    return os.path.join(out_dir, f"{scene_name}_{index:05d}.h5")


def ensure_writable(out_dir):
    try:
        os.makedirs(out_dir, exist_ok=True)
        probe = os.path.join(out_dir, ".warpsph_write_test")
        with open(probe, "w") as f:
            f.write("ok")
        os.remove(probe)
    except OSError as exc:
        raise WarpsphError(f"output directory {out_dir!r} cannot be written: {exc.strerror or exc}") from None


def part_path(path, rank):
    """The file of one rank's part of the snapshot at `path`."""
    return path[:-3] + f".r{int(rank)}.h5"


def write_snapshot(path, fields, attrs):
    """Write one snapshot atomically. fields: dict of numpy arrays (None: an index of parts, `attrs["parts"]`,
    with no particles of its own); attrs: dict of scalars/strings."""
    tmp = path + ".part"
    try:
        with h5py.File(tmp, "w") as f:
            for k, v in attrs.items():
                f.attrs[k] = json.dumps(v) if isinstance(v, (dict, list, tuple)) else v
            if fields is None:
                os.replace(tmp, path)
                return
            g = f.create_group("particles")
            for name in CORE_FIELDS + EXTRA_FIELDS:
                if name in fields:
                    g.create_dataset(name, data=np.ascontiguousarray(fields[name]))
            n = len(fields["m"])
            if attrs.get("dim", 3) == 1:
                g.create_dataset("zero", data=np.zeros(n, dtype=np.asarray(fields["x"]).dtype))
            # the XDMF's Polyvertex connectivity (VTK, ParaView and meshio read the cells from it)
            g.create_dataset("vertex", data=np.arange(n, dtype=np.int32))
        os.replace(tmp, path)
    except OSError as exc:
        try:
            os.remove(tmp)
        except OSError:
            pass
        raise WarpsphError(f"could not write snapshot {path!r}: {exc}") from None


def _read(path, names=None, attrs_only=False):
    """A snapshot file's attributes and its particle fields (only `names` where given). attrs_only: the
    attributes and the particle count from the datasets' shapes, reading no particle data."""
    if not os.path.exists(path):
        raise WarpsphError(f"snapshot {path!r} does not exist")
    try:
        with h5py.File(path, "r") as f:
            attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
            g = f["particles"] if "particles" in f else {}
            if attrs_only:
                return attrs, (int(g["m"].shape[0]) if "m" in g else 0)
            out = {name: g[name][()] for name in g
                   if name not in ("zero", "vertex") and (names is None or name in names)}
    except OSError as exc:
        raise WarpsphError(f"{path!r} is not a readable warpsph snapshot: {exc}") from None
    return attrs, out


def snapshot_info(path):
    """(time, particle count, parts) of a snapshot from its attributes and dataset shapes, reading no particle
    data: parts is the list of [part file, count] of a snapshot written in parts, else None."""
    attrs, n = _read(path, attrs_only=True)
    parts = json.loads(attrs["parts"]) if "parts" in attrs else None
    if parts:
        n = sum(int(c) for _, c in parts)
    return float(attrs["time"]), n, parts


def load_part(path, name, n, names=None):
    """One part of a snapshot written in parts (`name` from its index at `path`), checked against its count."""
    _, q = _read(os.path.join(os.path.dirname(path), name), names)
    got = len(q.get("m", q.get("x", ())))
    if got != int(n):
        raise WarpsphError(f"snapshot part {name!r} holds {got} particles; {path!r} says {int(n)}")
    return q


def join_parts(read):
    """Rows read from several parts (dicts of fields) as one, in id order (the fields all of them have)."""
    keys = [k for k in read[0] if all(k in q for q in read)]
    joined = {k: np.concatenate([q[k] for q in read]) for k in keys}
    order = np.argsort(joined["id"], kind="stable")
    return {k: v[order] for k, v in joined.items()}


def load_attrs(path):
    """A snapshot's attributes (params and parts decoded from JSON), reading no particle data."""
    attrs, _ = _read(path, attrs_only=True)
    if "parts" in attrs:
        attrs["parts"] = json.loads(attrs["parts"])
    if "params" in attrs:
        attrs["params"] = json.loads(attrs["params"])
    return attrs


def load(path):
    """Read a snapshot: returns dict(attrs=..., **fields) with params decoded from JSON. A snapshot written in
    parts (on several ranks) is read whole, its particles in id order."""
    attrs, out = _read(path)
    if "parts" in attrs:
        parts = json.loads(attrs["parts"])
        out = join_parts([load_part(path, name, n) for name, n in parts])
        attrs["parts"] = parts
    if "params" in attrs:
        attrs["params"] = json.loads(attrs["params"])
    out["attrs"] = attrs
    return out


def write_xdmf(out_dir, scene_name, entries, dim, precision="float64"):
    """entries: list of (file name, time, N[, parts]), parts a list of (part file, N) for a snapshot written in
    parts. Written atomically like the snapshots."""
    pb = 8 if precision == "float64" else 4
    lines = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', "  <Domain>",
             '    <Grid Name="particles" GridType="Collection" CollectionType="Temporal">']
    for entry in entries:
        fname, t, n = entry[:3]
        parts = entry[3] if len(entry) > 3 and entry[3] else None
        if parts is None:
            lines += _grid(fname, t, n, dim, pb, "      ")
            continue
        lines.append(f'      <Grid Name="{fname}" GridType="Collection" CollectionType="Spatial">')
        lines.append(f'        <Time Value="{t!r}"/>')
        for pname, pn in parts:
            lines += _grid(pname, None, pn, dim, pb, "        ")
        lines.append("      </Grid>")
    lines += ["    </Grid>", "  </Domain>", "</Xdmf>", ""]
    path = os.path.join(out_dir, f"{scene_name}.xdmf")
    tmp = path + ".part"
    with open(tmp, "w") as f:
        f.write("\n".join(lines))
    os.replace(tmp, path)
    return path


def _grid(fname, t, n, dim, pb, pad):
    """The XDMF lines of one particle file's grid (a time's, or, with t None, one part of a time's collection),
    indented by `pad`."""
    geo = {1: "X_Y_Z", 2: "XY", 3: "XYZ"}[dim]
    src = f"{fname}:/particles"
    lines = [f'<Grid Name="{fname}" GridType="Uniform">']
    if t is not None:
        lines.append(f'  <Time Value="{t!r}"/>')
    lines.append(f'  <Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1">'
                 f'<DataItem Dimensions="{n}" NumberType="Int" Precision="4" Format="HDF">{src}/vertex</DataItem>'
                 f'</Topology>')
    lines.append(f'  <Geometry GeometryType="{geo}">')
    if dim == 1:
        for ds in ("x", "zero", "zero"):
            lines.append(f'    <DataItem Dimensions="{n}" Format="HDF" Precision="{pb}">{src}/{ds}</DataItem>')
    else:
        lines.append(f'    <DataItem Dimensions="{n} {dim}" Format="HDF" Precision="{pb}">{src}/x</DataItem>')
    lines.append("  </Geometry>")
    for name in ("rho", "p", "e", "m", "h", "alpha", "div_v"):
        lines.append(f'  <Attribute Name="{name}" Center="Node"><DataItem Dimensions="{n}" Format="HDF" '
                     f'Precision="{pb}">{src}/{name}</DataItem></Attribute>')
    # tag (0 fluid, 1 ghost, 3 frozen buffer or outlet, 4 inlet, 5 driven) and id, so a viewer can hide what is not
    # fluid and follow a particle
    for name, prec in (("tag", 4), ("id", 8)):
        lines.append(f'  <Attribute Name="{name}" Center="Node"><DataItem Dimensions="{n}" NumberType="Int" '
                     f'Precision="{prec}" Format="HDF">{src}/{name}</DataItem></Attribute>')
    if dim == 1:
        # one component is a scalar to VTK (a 1-component Vector makes its XdmfReader warn)
        lines.append(f'  <Attribute Name="vx" Center="Node" AttributeType="Scalar"><DataItem Dimensions="{n} 1" '
                     f'Format="HDF" Precision="{pb}">{src}/v</DataItem></Attribute>')
    else:
        lines.append(f'  <Attribute Name="v" Center="Node" AttributeType="Vector"><DataItem Dimensions="{n} {dim}" '
                     f'Format="HDF" Precision="{pb}">{src}/v</DataItem></Attribute>')
    lines.append("</Grid>")
    return [pad + ln for ln in lines]


def snapshot_attrs(solver, params):
    st = solver.clock_state()
    return {"time": st["time"], "step": st["step"], "dim": solver.dim, "gamma": float(solver.scene.gamma),
            "scene": solver.scene.name, "params": params, "version": __version__, "dt": st["dt"],
            "dt_prev": st["dt_prev"], "last_reorder": st["last_reorder"], "dt_next": st["dt_next"],
            "chunk_cap": st["chunk_cap"], "last_adapt": st["last_adapt"], "last_refill": st["last_refill"],
            "next_id": st["next_id"],
            "precision": solver.opts.precision, "integrator": "kdk" if solver.kdk else "rk2",
            "fallback_step": -1 if solver.fallback is None else int(solver.fallback[0]),
            "fallbacks": len(solver.fallback_log)}
