"""Run under mpiexec by tests/test_mpi.py: each rank reads its rows of a snapshot written in parts
(warpsph.domains.read_local_snapshot) and writes, as JSON to OUT.r<rank>.json, the ids it got, the ids the
whole-snapshot path gives it (io.load, then its cells), and the parts it read whole.

  python read_parts.py SCENE SNAPSHOT OUT [name=value ...]
"""
import json
import sys
from types import SimpleNamespace

import numpy as np

from warpsph import domains, io
from warpsph.mpi import world
from warpsph.run import build_scene, parse_params


def main():
    scene_name, path, out = sys.argv[1:4]
    sc = build_scene(scene_name, parse_params(sys.argv[4:]))
    comm = world()
    whole = []
    load_part = io.load_part

    def counted(p, name, n, names=None):
        if names is None:
            whole.append(name)
        return load_part(p, name, n, names)

    io.load_part = counted
    s = SimpleNamespace(comm=comm, dim=sc.dim,
                        decomposition=domains.Decomposition(sc.dim, sc.domain, sc.periodic, comm.size))
    rows = domains.read_local_snapshot(s, path, io.load_attrs(path))
    io.load_part = load_part
    ref = domains.local_snapshot(s, io.load(path))
    same = all(np.array_equal(rows[k], ref[k]) for k in ref) and sorted(rows) == sorted(ref)
    with open(f"{out}.r{comm.rank}.json", "w") as f:
        json.dump({"ids": np.asarray(rows["id"]).tolist(), "same": bool(same), "whole": whole}, f)


if __name__ == "__main__":
    main()
