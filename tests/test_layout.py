"""The house's layout: the stage list a run prints is the list it runs, the README's map names files that
exist, and the fingerprint check tells a changed state from an unchanged one."""
import os
import re

import numpy as np
import pytest

from benchmarks.fingerprint import compare, fingerprint
from tests.conftest import ROOT, SCENES
from warpsph import integrators
from warpsph.run import build_scene
from warpsph.solver import Solver


def _recording(s):
    """Wrap every stage of the solver's lists so that running it appends its name to a log."""
    log = []

    def wrap(stage):
        def run(solver, ev):
            log.append(stage.name)
            return stage.run(solver, ev)
        return stage._replace(run=run)

    s.evaluation = [wrap(st) for st in s.evaluation]
    s.after_step = [wrap(st) for st in s.after_step]
    if s.projection is not None:
        s.projection = wrap(s.projection)
    return log


def test_the_printed_stage_list_is_the_list_that_runs():
    """An adaptive cylinder (walls, open boundaries, adaptivity, shifting on) with each integrator: one step
    launches exactly the stages that describe() names between choose_dt and the clock, in that order."""
    for integrator in ("kdk", "rk2"):
        sc = build_scene(os.path.join(SCENES, "cylinder.py"), {"dx": 0.05, "adapt": True, "t_end": 0.01})
        sc.options.update(integrator=integrator, shift=True)
        s = Solver(sc, device="cpu")
        s.initialise()
        log = _recording(s)
        integrators.step(s)
        kernels_only = {"choose_dt", "save", "kdk_drift (kick dt/2, drift, predict)", "kdk_kick", "rk2_stage1",
                        "rk2_stage2", "clock", "health"}
        named = [n for n in integrators.step_names(s) if n not in kernels_only]
        assert log == named, (integrator, log, named)
        assert "walls (ghosts, wall distance)" in log and "shock-limited shifting" in log
        assert "open boundaries (inlet -> fluid, fluid -> outlet)" in log
        text = s.describe()
        assert " -> ".join(integrators.step_names(s)) in text


def test_readme_map_names_existing_paths():
    text = open(os.path.join(ROOT, "README.md")).read()
    block = re.search(r"## Where things are\n(.*?)\n## ", text, re.S)
    assert block, "README needs its '## Where things are' section"
    paths = re.findall(r"`((?:warpsph|kernels|scenes|benchmarks|docs)/[\w/.]*)`", block.group(1))
    assert len(paths) >= 15
    for p in paths:
        assert os.path.exists(os.path.join(ROOT, p)), p


def test_fingerprint_tells_a_changed_state_from_an_unchanged_one():
    a, b = fingerprint("shock_tube"), fingerprint("shock_tube")
    assert compare({"t": a}, {"t": b}) == []
    assert a["steps"] > 100 and set(a["stored"]) >= {"x", "v", "rho", "e", "h", "id"}
    c = {**a, "stored": dict(a["stored"], rho="0" * 16), "by_id": dict(a["by_id"], rho="0" * 16)}
    assert compare({"t": a}, {"t": c}) == ["t: field rho differs"]
    c = {**a, "stored": dict(a["stored"], rho="0" * 16)}  # the same values in another order
    assert compare({"t": a}, {"t": c}) == ["t: field rho differs (order only)"]
    assert np.isfinite(a["wall"])


def test_scenes_use_the_public_api_only():
    """A scene (shipped or the README's example) imports nothing from the Warp kernels nor Warp itself: what it
    needs (the kernel support, the tags, the builders, the driven states) comes from warpsph's public modules."""
    import ast
    files = [os.path.join(SCENES, f) for f in sorted(os.listdir(SCENES)) if f.endswith(".py")]
    files += [os.path.join(ROOT, "docs", "examples", f) for f in sorted(os.listdir(os.path.join(ROOT, "docs", "examples")))
              if f.endswith(".py")]
    assert len(files) >= 10
    for path in files:
        tree = ast.parse(open(path).read())
        for node in ast.walk(tree):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            for name in names:
                assert not (name == "warp" or name.startswith("warp.") or name.startswith("warpsph.kernels")
                            or name.startswith("kernels")), (os.path.basename(path), name)


def test_scene_measures_are_the_librarys():
    """A scene's `measure()` is one call into warpsph.analysis, where the measures live (and are tested) with the
    theory they compare against; the scene only passes its own parameters on."""
    import ast
    found = 0
    for f in sorted(os.listdir(SCENES)):
        if not f.endswith(".py"):
            continue
        tree = ast.parse(open(os.path.join(SCENES, f)).read())
        analysis = {a.asname or a.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
                    and (node.module or "").startswith("warpsph.analysis") for a in node.names}
        for node in tree.body:
            if isinstance(node, ast.FunctionDef) and node.name == "measure":
                found += 1
                body = [b for b in node.body if not (isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant))]
                assert len(body) == 1 and isinstance(body[0], ast.Return) and isinstance(body[0].value, ast.Call), f
                assert getattr(body[0].value.func, "id", None) in analysis, f
    assert found >= 6


def test_no_library_module_is_over_400_lines():
    """The house stays one a newcomer can read: every module of warpsph/ and kernels/ within 400 lines."""
    long = []
    for top in ("warpsph", "kernels"):
        for folder, _, files in os.walk(os.path.join(ROOT, top)):
            for f in files:
                if f.endswith(".py"):
                    n = sum(1 for _ in open(os.path.join(folder, f)))
                    if n > 400:
                        long.append((os.path.relpath(os.path.join(folder, f), ROOT), n))
    assert not long, long


def test_method_map_names_kernels_and_funcs_that_exist():
    """docs/method.md maps equations to `kernels/NAME.py` kernels and funcs: each name it gives for a kernel
    module is defined in that module."""
    text = open(os.path.join(ROOT, "docs", "method.md")).read()
    rows = [r for r in text.splitlines() if r.startswith("|") and "kernels/" in r]
    assert len(rows) >= 25
    checked = 0
    for row in rows:
        where = row.rstrip("|").split("|")[-1]
        for part in where.split(";"):  # "`kernels/m.py` `k1`, `k2` ...; stage `name`"
            for chunk in part.split("`kernels/")[1:]:
                mod, rest = chunk.split(".py`", 1)
                src = open(os.path.join(ROOT, "kernels", f"{mod}.py")).read()
                for name in re.findall(r"`(\w+)`", rest):
                    assert re.search(rf"def {name}\(", src), (mod, name)
                    checked += 1
    assert checked >= 40, checked


def test_feature_options_live_with_their_features_and_answer_to_flat_names():
    """SolverOptions keeps what every run has; adaptivity's and walls' options are AdaptOptions and WallOptions
    (in their feature modules), set and read by their flat names too (SolverOptions(ds_min=...), opts.shield,
    -o c_r=...), validated by their own dataclass, and recorded nested (run.json's options)."""
    import copy
    import dataclasses

    from warpsph.errors import WarpsphError
    from warpsph.features.adaptivity import AdaptOptions
    from warpsph.features.walls import WallOptions
    from warpsph.scene import SolverOptions
    core = {f.name for f in dataclasses.fields(SolverOptions)}
    assert not core & {f.name for f in dataclasses.fields(AdaptOptions)}
    assert not core & {f.name for f in dataclasses.fields(WallOptions)}
    o = SolverOptions(adapt=True, ds_min=0.01, shield=0.3)
    assert o.adaptivity.ds_min == o.ds_min == 0.01 and o.walls.shield == o.shield == 0.3
    o.update(c_r=1.3, ghost_volume_count="false")
    assert o.adaptivity.c_r == 1.3 and o.walls.ghost_volume_count is False
    d = dataclasses.asdict(o)
    assert d["adaptivity"]["c_r"] == 1.3 and d["walls"]["shield"] == 0.3 and "c_r" not in d
    assert copy.deepcopy(o) == o
    for bad, words in (({"c_r": 0.5}, "c_r=0.5 must exceed 1"), ({"shield": -1.0}, "shield=-1.0 must be >= 0"),
                       ({"ghost_velocity": "mirror"}, "ghost_velocity='mirror' must be one of"),
                       ({"cfll": 1}, "unknown solver option 'cfll'")):
        with pytest.raises(WarpsphError, match=words):
            SolverOptions(adapt=True).update(**bad)
    with pytest.raises(WarpsphError, match="unknown solver option 'foo'"):
        SolverOptions(foo=1)


def test_the_device_checkpoint_is_lent_only_once_its_chunk_stands():
    """The driver's device checkpoint serves a reorder or compaction as scratch (warpsph.stages.spare) only after
    the chunk it was taken for was accepted, and never before the next chunk's checkpoint is taken; a rollback to
    a checkpoint that was lent raises instead of restoring a spoiled state."""
    import os

    import pytest

    from tests.conftest import TEST_SCENES
    from warpsph.driver import checkpoint, rollback
    from warpsph.run import build_scene
    from warpsph.solver import Solver
    from warpsph.stages import spare

    sc = build_scene(os.path.join(TEST_SCENES, "box.py"), {"n": 8, "dim": 2, "amplitude": 0.1, "t_end": 1.0})
    s = Solver(sc, device="cpu")
    s.advance_to(0.01)
    p = s.particles
    lent = spare(s, p, "x")
    assert lent is s._ckpt[s._ckpt_names.index((p, "x"))]  # the chunk stood: its checkpoint is spare
    assert spare(s, s, "s_prev") is not None and spare(s, p, "no such field") is None
    with pytest.raises(RuntimeError, match="served as scratch"):
        rollback(s)
    checkpoint(s)  # a new chunk's checkpoint: held for its rollback, lent to nobody
    assert spare(s, p, "x") is None
    rollback(s)

