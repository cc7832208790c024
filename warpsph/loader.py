"""Scene scripts: the shipped ones, finding one by name or path, importing it, its parameters and their types,
and building its Scene with the values given (defaults filled in, types checked)."""
import importlib.util
import inspect
import json
import os

from warpsph.errors import WarpsphError


def shipped_scenes():
    """{name: path} of the scenes that ship with warpsph (the package warpsph.scenes, the repository's scenes/)."""
    here = os.path.dirname(os.path.abspath(__file__))
    folders = [os.path.join(os.path.dirname(here), "scenes")]
    try:
        import warpsph.scenes as pkg
        folders.insert(0, os.path.dirname(os.path.abspath(pkg.__file__)))
    except ImportError:
        pass
    for folder in folders:
        if os.path.isdir(folder):
            return {f[:-3]: os.path.join(folder, f) for f in sorted(os.listdir(folder))
                    if f.endswith(".py") and not f.startswith("_")}
    return {}


def scene_summary(path):
    """The first line of a scene script's docstring, read without importing it."""
    import ast
    try:
        doc = ast.get_docstring(ast.parse(open(path).read()))
    except (OSError, SyntaxError):
        return ""
    return doc.strip().splitlines()[0] if doc else ""


def resolve_scene(name):
    """A scene script's path: a file that exists, or the name of a shipped scene (with or without .py)."""
    if os.path.isfile(name):
        return name
    base = os.path.basename(name)
    key = base[:-3] if base.endswith(".py") else base
    ship = shipped_scenes()
    if os.sep not in name and key in ship:
        return ship[key]
    if os.sep in name or name.endswith(".py"):
        raise WarpsphError(f"scene file {name!r} not found")
    raise WarpsphError(f"no scene named {name!r}: give a scene script's path or one of {', '.join(ship)} "
                       f"(warpsph scenes lists them)")


def load_scene_module(path):
    path = resolve_scene(path)
    name = "warpsph_scene_" + os.path.splitext(os.path.basename(path))[0]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise WarpsphError(f"{path!r} is not a Python scene script")
    mod = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(mod)
    except WarpsphError:
        raise
    except Exception as exc:
        raise WarpsphError(f"scene script {path!r} failed to import: {type(exc).__name__}: {exc}") from exc
    if not callable(getattr(mod, "scene", None)):
        raise WarpsphError(f"scene script {path!r} defines no function scene(**params)")
    return mod


def scene_signature(mod):
    sig = inspect.signature(mod.scene)
    return {n: p.default for n, p in sig.parameters.items()
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}


def build_scene(path, params):
    params = dict(params)
    mod = load_scene_module(path)
    defaults = scene_signature(mod)
    unknown = sorted(set(params) - set(defaults))
    if unknown:
        raise WarpsphError(f"unknown scene parameter(s) {', '.join(unknown)} for {os.path.basename(path)}; "
                           f"valid: {', '.join(sorted(defaults))}")
    for k, v in list(params.items()):
        d = defaults[k]
        if isinstance(d, bool):
            # true/false/yes/no/on/off read as booleans already; 1 and 0 are booleans too, nothing else is
            if isinstance(v, bool) or (isinstance(v, int) and v in (0, 1)):
                params[k] = bool(v)
            else:
                raise WarpsphError(f"parameter {k}={v!r} must be true or false (or 1/0, yes/no; default {d!r})")
            continue
        if isinstance(d, (int, float)) and (isinstance(v, bool) or not isinstance(v, (int, float))):
            raise WarpsphError(f"parameter {k}={v!r} must be a number (default {d!r})")
        if isinstance(d, int) and isinstance(v, float):
            if not v.is_integer():
                raise WarpsphError(f"parameter {k}={v!r} must be an integer (default {d!r})")
            params[k] = int(v)
        if isinstance(d, tuple) and isinstance(v, list):
            v = params[k] = tuple(v)  # a list from Python or a run record's JSON
        if isinstance(d, tuple) and not isinstance(v, tuple):
            raise WarpsphError(f"parameter {k}={v!r} must be a comma list like {','.join(map(str, d))}")
        if isinstance(d, tuple) and len(v) != len(d):
            raise WarpsphError(f"parameter {k}={v!r} needs {len(d)} values (default {','.join(map(str, d))})")
    used = dict(defaults)
    used.update(params)
    g = used.get("gamma")
    if isinstance(g, (int, float)) and not isinstance(g, bool) and not g > 1:
        raise WarpsphError(f"gamma must be > 1 for an ideal gas, got gamma = {float(g)!r}")
    try:
        sc = mod.scene(**params)
    except WarpsphError:
        raise
    except Exception as exc:
        raise WarpsphError(f"scene {os.path.basename(path)} failed with parameters "
                           f"{json.dumps(params, default=str)}: {type(exc).__name__}: {exc}") from exc
    # the values used: what was given, the defaults, and what the scene resolved itself (scenes
    # put automatic choices, e.g. eta = 0 meaning "the kernel's default", into Scene.params)
    used.update(sc.params or {})
    sc.params = {k: (list(v) if isinstance(v, tuple) else v) for k, v in used.items()}
    return sc
