"""Parsing of study inputs: ``--vary KEY=V1,V2``, ``--vary KEY=LO:HI``, fractions, ``KEY[i]``.

Values are numbers or simple fractions ``a/b`` (``1/3`` is the paper's "one-third times"),
parsed here to floats before they reach :func:`dct_mount_sim.params.load_config`. A key is a
``--set`` key of a numeric parameter (``mount.stiffness_scale``, ``scenario.duration_s``,
``controller.launch_target_rpm``...) or one element ``KEY[i]`` of a numeric list parameter
(``mount.left.damping_n_s_per_m[0]``, ``engine.harmonic_amplitudes[0]``). Keys are checked
against the loaded configuration before anything runs, so a misspelt key is bad input
(exit 2), while a value the configuration rejects (negative stiffness, unstable step) is a
failed *case* reported with the results.
"""

from __future__ import annotations

import dataclasses
import difflib
import itertools
import math
import re
from dataclasses import dataclass

from ..errors import InputError
from ..params.loader import split_assignment

_FRACTION = re.compile(r"^\s*([-+]?[0-9.]+(?:[eE][-+]?[0-9]+)?)\s*/\s*([-+]?[0-9.]+(?:[eE][-+]?[0-9]+)?)\s*$")
_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_.]*?)(?:\[(\d+)\])?$")
VEHICLE_SECTIONS = ("engine", "driveline", "clutch", "gears", "mount", "vehicle", "solver", "cosim")
SCENARIO_SECTIONS = ("initial", "controller", "driver")


def parse_number(text: str, what: str) -> float:
    """A finite float from ``text`` (decimal, exponent or fraction ``a/b``), else InputError."""
    s = str(text).strip()
    m = _FRACTION.match(s)
    try:
        num, den = (float(m.group(1)), float(m.group(2))) if m else (float(s), 1.0)
    except ValueError:
        raise InputError(f"{what}: {s!r} is not a number (use a decimal or a fraction a/b)") from None
    if den == 0:
        raise InputError(f"{what}: {s!r} divides by zero")
    v = num / den
    if not math.isfinite(v):
        raise InputError(f"{what}: {s!r} is not a finite number")
    return v


def _split_key(text: str, option: str) -> tuple[str, str]:
    return split_assignment(text, option, InputError, expected="KEY=...")


def parse_vary_values(text: str) -> tuple[str, list[float]]:
    """``KEY=V1,V2,...`` -> (key, values)."""
    key, raw = _split_key(text, "--vary")
    items = [s.strip() for s in raw.split(",")]
    if not raw.strip() or all(not s for s in items):
        raise InputError(f"--vary {key}: empty value list")
    if any(not s for s in items):
        raise InputError(f"--vary {key}: empty value in {raw!r}")
    if len(items) == 1 and ":" in items[0]:
        raise InputError(f"--vary {key}: give a list V1,V2,... (LO:HI bounds are for optimize/calibrate)")
    return key, [parse_number(s, f"--vary {key}") for s in items]


def parse_bounds(text: str) -> tuple[str, float, float]:
    """``KEY=LO:HI`` -> (key, lo, hi) with lo < hi."""
    key, raw = _split_key(text, "--vary")
    if raw.count(":") != 1:
        raise InputError(f"--vary {key}: expected bounds LO:HI, got {raw!r}")
    a, b = raw.split(":")
    if not a.strip() or not b.strip():
        raise InputError(f"--vary {key}: expected bounds LO:HI, got {raw!r}")
    lo, hi = parse_number(a, f"--vary {key}"), parse_number(b, f"--vary {key}")
    if not lo < hi:
        raise InputError(f"--vary {key}: lower bound {lo:g} must be below upper bound {hi:g}")
    return key, lo, hi


def parse_band(text: str, what: str) -> tuple[float, float]:
    """``LO:HI`` -> (lo, hi) with lo < hi."""
    if text.count(":") != 1:
        raise InputError(f"{what}: expected LO:HI, got {text!r}")
    a, b = text.split(":")
    lo, hi = parse_number(a, what), parse_number(b, what)
    if not lo < hi:
        raise InputError(f"{what}: lower bound {lo:g} must be below upper bound {hi:g}")
    return lo, hi


def normalize_overrides(overrides) -> list[str]:
    """``--set`` strings with fraction values ``a/b`` replaced by decimals (others unchanged)."""
    out = []
    for o in overrides or ():
        if "=" in o:
            key, raw = o.split("=", 1)
            if _FRACTION.match(raw):
                o = f"{key}={format_value(parse_number(raw, f'--set {key.strip()}'))}"
        out.append(o)
    return out


def format_value(v) -> str:
    """A number as YAML the loader reads back exactly (floats always with a dot)."""
    if isinstance(v, bool):
        raise TypeError("bool is not a parameter value")
    if isinstance(v, int):
        return str(v)
    s = repr(float(v))
    mant, _, exp = s.partition("e")
    if "." not in mant:
        mant += ".0"
    return mant + (f"e{exp}" if exp else "")


@dataclass(frozen=True)
class KeyInfo:
    """A resolved study key.

    Attributes
    ----------
    key : str       as given (``mount.left.damping_n_s_per_m[0]``)
    base : str      the ``--set`` key (``mount.left.damping_n_s_per_m``)
    index : int or None
    is_int : bool   the parameter is an integer
    current : float or int   its value in the configuration the key was resolved on
    whole : tuple or None    the complete list value for an indexed key
    """

    key: str
    base: str
    index: int | None
    is_int: bool
    current: float
    whole: tuple | None = None


def _unknown(key: str, name: str, choices) -> InputError:
    near = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.6)
    hint = f" (did you mean '{near[0]}'?)" if near else ""
    return InputError(f"--vary {key}: unknown key{hint}")


def resolve_key(cfg, key: str) -> KeyInfo:
    """Resolve a study key on a loaded Config; InputError if it is not a numeric parameter."""
    m = _KEY.match(key.strip())
    if not m:
        raise InputError(f"--vary {key}: malformed key (expected section.name or section.name[i])")
    base, idx = m.group(1), m.group(2)
    parts = base.split(".")
    if len(parts) < 2:
        raise InputError(f"--vary {key}: give section.key")
    head = parts[0]
    if head in VEHICLE_SECTIONS:
        obj, rest = getattr(cfg, head), parts[1:]
    elif head == "scenario":
        obj, rest = cfg.scenario, parts[1:]
    elif head in SCENARIO_SECTIONS:
        obj, rest = getattr(cfg.scenario, head), parts[1:]
    elif head == "events":
        raise InputError(f"--vary {key}: event windows are not numeric parameters")
    else:
        raise _unknown(key, head, VEHICLE_SECTIONS + SCENARIO_SECTIONS + ("scenario",))
    for i, name in enumerate(rest):
        if not dataclasses.is_dataclass(obj):
            raise InputError(f"--vary {key}: '{'.'.join(parts[:i + 1])}' is not a section")
        names = [f.name for f in dataclasses.fields(obj)]
        if head == "scenario" and i == 0 and name not in ("duration_s",):
            raise InputError(f"--vary {key}: only scenario.duration_s is numeric in 'scenario'")
        if name not in names:
            raise _unknown(key, name, names)
        obj = getattr(obj, name)
    val = obj
    if idx is not None:
        if not isinstance(val, tuple):
            raise InputError(f"--vary {key}: {base} is not a list")
        i = int(idx)
        if i >= len(val):
            raise InputError(f"--vary {key}: index {i} out of range ({base} has {len(val)} items)")
        el = val[i]
        if isinstance(el, bool) or not isinstance(el, (int, float)):
            raise InputError(f"--vary {key}: {base}[{i}] is not a number")
        return KeyInfo(key, base, i, isinstance(el, int), el, tuple(val))
    if isinstance(val, tuple):
        raise InputError(f"--vary {key}: {base} is a list; vary one element as {base}[i]")
    if isinstance(val, bool) or not isinstance(val, (int, float)):
        raise InputError(f"--vary {key}: {base} is not a numeric parameter")
    return KeyInfo(key, base, None, isinstance(val, int), val)


def check_value(info: KeyInfo, value: float) -> float | int:
    """The value in the parameter's type (InputError for a non-integer value of an int key)."""
    if info.is_int:
        if value != int(value):
            raise InputError(f"--vary {info.key}: integer parameter, got {value:g}")
        return int(value)
    return float(value)


def overrides_for(infos: dict[str, KeyInfo], assignment: dict) -> list[str]:
    """``--set`` strings realising ``assignment`` ({key: value}); list elements are merged."""
    out, lists = [], {}
    for key, value in assignment.items():
        info = infos[key]
        if info.index is None:
            out.append(f"{info.base}={format_value(value)}")
        else:
            lst = lists.setdefault(info.base, list(info.whole))
            lst[info.index] = value
    for base, lst in lists.items():
        out.append(f"{base}=[{', '.join(format_value(v) for v in lst)}]")
    return out


def full_factorial(vary: list[tuple[str, list]]) -> list[dict]:
    """All combinations (first key varies slowest), as a list of {key: value}."""
    keys = [k for k, _ in vary]
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*(v for _, v in vary))]
