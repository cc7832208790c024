"""Snapshots: one HDF5 file per output time plus an XDMF index that ParaView opens as a series.

File layout (OUT/<scene>_<5-digit index>.h5):
  attributes  time, step, dim, gamma, scene, params (JSON of every scene parameter), version,
              dt, dt_prev, dt_next, last_reorder, chunk_cap, last_adapt, next_id (what a restart needs to continue bit for bit)
  particles/  x, v (N x dim), m, rho, p, e, h, id, tag, and alpha, cs, div_v, shock, ds,
              entropy_prev (the dissipation switch's memory), and with the leapfrog integrator acc
              and dedt (the rates its next opening kick uses)
Writes go to a temporary name in the same folder and are renamed into place, so a killed run
never leaves a half-written file under a final name.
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


def write_snapshot(path, fields, attrs):
    """Write one snapshot atomically. fields: dict of numpy arrays; attrs: dict of scalars/strings."""
    tmp = path + ".part"
    try:
        with h5py.File(tmp, "w") as f:
            for k, v in attrs.items():
                f.attrs[k] = json.dumps(v) if isinstance(v, (dict, list, tuple)) else v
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


def load(path):
    """Read a snapshot: returns dict(attrs=..., **fields) with params decoded from JSON."""
    if not os.path.exists(path):
        raise WarpsphError(f"snapshot {path!r} does not exist")
    try:
        with h5py.File(path, "r") as f:
            attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
            out = {name: f["particles"][name][()] for name in f["particles"] if name not in ("zero", "vertex")}
    except OSError as exc:
        raise WarpsphError(f"{path!r} is not a readable warpsph snapshot: {exc}") from None
    if "params" in attrs:
        attrs["params"] = json.loads(attrs["params"])
    out["attrs"] = attrs
    return out


def write_xdmf(out_dir, scene_name, entries, dim, precision="float64"):
    """entries: list of (file name, time, N). Written atomically like the snapshots."""
    pb = 8 if precision == "float64" else 4
    lines = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', "  <Domain>",
             '    <Grid Name="particles" GridType="Collection" CollectionType="Temporal">']
    geo = {1: "X_Y_Z", 2: "XY", 3: "XYZ"}[dim]
    for fname, t, n in entries:
        lines.append(f'      <Grid Name="{fname}" GridType="Uniform">')
        lines.append(f'        <Time Value="{t!r}"/>')
        lines.append(f'        <Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1">'
                     f'<DataItem Dimensions="{n}" NumberType="Int" Precision="4" Format="HDF">'
                     f'{fname}:/particles/vertex</DataItem></Topology>')
        lines.append(f'        <Geometry GeometryType="{geo}">')
        if dim == 1:
            for ds in ("x", "zero", "zero"):
                lines.append(f'          <DataItem Dimensions="{n}" Format="HDF" Precision="{pb}">'
                             f'{fname}:/particles/{ds}</DataItem>')
        else:
            lines.append(f'          <DataItem Dimensions="{n} {dim}" Format="HDF" Precision="{pb}">'
                         f'{fname}:/particles/x</DataItem>')
        lines.append("        </Geometry>")
        for name in ("rho", "p", "e", "m", "h", "alpha", "div_v"):
            lines.append(f'        <Attribute Name="{name}" Center="Node"><DataItem Dimensions="{n}" '
                         f'Format="HDF" Precision="{pb}">{fname}:/particles/{name}</DataItem></Attribute>')
        # tag (0 fluid, 1 ghost, 3 frozen buffer or outlet, 4 inlet, 5 driven) and id, so a viewer can hide
        # what is not fluid and follow a particle
        for name, prec in (("tag", 4), ("id", 8)):
            lines.append(f'        <Attribute Name="{name}" Center="Node"><DataItem Dimensions="{n}" NumberType="Int" '
                         f'Precision="{prec}" Format="HDF">{fname}:/particles/{name}</DataItem></Attribute>')
        if dim == 1:
            # one component is a scalar to VTK (a 1-component Vector makes its XdmfReader warn)
            lines.append(f'        <Attribute Name="vx" Center="Node" AttributeType="Scalar"><DataItem '
                         f'Dimensions="{n} 1" Format="HDF" Precision="{pb}">{fname}:/particles/v</DataItem>'
                         f'</Attribute>')
        else:
            lines.append(f'        <Attribute Name="v" Center="Node" AttributeType="Vector"><DataItem '
                         f'Dimensions="{n} {dim}" Format="HDF" Precision="{pb}">{fname}:/particles/v</DataItem>'
                         f'</Attribute>')
        lines.append("      </Grid>")
    lines += ["    </Grid>", "  </Domain>", "</Xdmf>", ""]
    path = os.path.join(out_dir, f"{scene_name}.xdmf")
    tmp = path + ".part"
    with open(tmp, "w") as f:
        f.write("\n".join(lines))
    os.replace(tmp, path)
    return path


def snapshot_attrs(solver, params):
    st = solver.clock_state()
    return {"time": st["time"], "step": st["step"], "dim": solver.dim, "gamma": float(solver.scene.gamma),
            "scene": solver.scene.name, "params": params, "version": __version__, "dt": st["dt"],
            "dt_prev": st["dt_prev"], "last_reorder": st["last_reorder"], "dt_next": st["dt_next"],
            "chunk_cap": st["chunk_cap"], "last_adapt": st["last_adapt"], "next_id": st["next_id"],
            "precision": solver.opts.precision, "integrator": "kdk" if solver.kdk else "rk2",
            "fallback_step": -1 if solver.fallback is None else int(solver.fallback[0]),
            "fallbacks": len(solver.fallback_log)}
