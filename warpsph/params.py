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


def parse_params(pairs):
    out = {}
    for item in pairs or []:
        if "=" not in item:
            raise WarpsphError(f"malformed parameter {item!r}: use -p name=value")
        k, v = item.split("=", 1)
        k = k.strip()
        if not k.isidentifier():
            raise WarpsphError(f"malformed parameter name {k!r} in {item!r}")
        out[k] = parse_value(v)
    return out
