"""Parameter values from text (`-p name=value`, `-o name=value`): numbers, comma lists of numbers, booleans,
strings."""
import math

from warpsph.errors import WarpsphError


def parse_value(text):
    """-p values: numbers, comma lists of numbers, true/false, or strings."""
    t = text.strip()
    low = t.lower()
    if low in ("true", "yes", "on"):
        return True
    if low in ("false", "no", "off"):
        return False
    if "," in t:
        parts = [p.strip() for p in t.split(",")]
        try:
            return tuple(_number(p) for p in parts)
        except ValueError:
            raise WarpsphError(f"malformed list value {text!r}: every item must be a number") from None
    try:
        return _number(t)
    except ValueError:
        return t


def _number(s):
    try:
        return int(s)
    except ValueError:
        v = float(s)
        if not math.isfinite(v):
            raise ValueError(s)
        return v


def parse_params(pairs, raw=()):
    """{name: value} from name=value texts; the names in `raw` keep their text (parsed by their own reader)."""
    out = {}
    for item in pairs or []:
        if "=" not in item:
            raise WarpsphError(f"malformed parameter {item!r}: use -p name=value")
        k, v = item.split("=", 1)
        k = k.strip()
        if not k.isidentifier():
            raise WarpsphError(f"malformed parameter name {k!r} in {item!r}")
        out[k] = v.strip() if k in raw else parse_value(v)
    return out


def parse_boxes(value):
    """Boxes from the command line (-o refine_boxes=...): text "lo... hi...; lo... hi..." (numbers separated by
    spaces or commas, boxes by ";"), or one box as the comma list of its 2 d numbers; as ((lo...), (hi...))
    pairs (checked against the dimension by SolverOptions.boxes)."""
    if isinstance(value, (tuple, list)) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                  for v in value):
        texts = [" ".join(str(v) for v in value)]
    elif isinstance(value, str):
        texts = [t for t in value.split(";") if t.strip()]
    else:
        raise WarpsphError(f"refine_boxes={value!r}: give the boxes as text, \"x0 y0 x1 y1; ...\"")
    out = []
    for text in texts:
        try:
            vals = [float(v) for v in text.replace(",", " ").split()]
        except ValueError:
            raise WarpsphError(f"solver option refine_boxes: box {text.strip()!r} is not a list of numbers") from None
        if len(vals) % 2 or not vals:
            raise WarpsphError(f"solver option refine_boxes: box {text.strip()!r} needs lo and hi corners "
                               f"(2 x dim numbers)")
        k = len(vals) // 2
        out.append((tuple(vals[:k]), tuple(vals[k:])))
    return tuple(out)
