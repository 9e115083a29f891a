"""Frozen parameter trees with dotted keys: the machinery behind :class:`~toolkit.scenario.Scenario`
and every controller's parameter dataclass.

A *section* is a frozen dataclass whose fields are either other sections or *leaves*. A leaf is
declared with :func:`leaf` (unit, kind, check, documentation) and holds a :class:`~toolkit.params.Param`
(``kind="scalar"``, ``"int"``, ``"str"``, ``"bool"``) or a tuple of one Param per joint
(``kind="joint"``). Every value therefore carries its unit and its provenance.

* :func:`set_key` returns a copy with one dotted key changed (``"varsigma"``, ``"rbf.grid"``),
  refusing an unknown key, a wrong shape, a wrong unit or a value out of range with one clear
  :class:`~toolkit.errors.InputError`;
* :func:`to_dict` / :func:`from_dict` round-trip a section through plain JSON types exactly;
* :func:`keys` lists every leaf (for the README and ``scorbot scenario --keys``).
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field, fields, is_dataclass

from .errors import InputError
from .params import Param

__all__ = [
    "leaf", "LeafInfo", "set_key", "get_leaf", "put_leaf", "to_dict", "from_dict", "keys", "joint", "plain",
    "extend_joints", "EXTEND_RULE",
]  # fmt: skip

N_JOINTS = 2  # the Scorbot's: a scalar given for a per-joint key is stored twice
MAX_JOINTS = 12  # the longest serial chain served (toolkit.chain.MAX_CHAIN_DOF)
USER = "choice: user (--set {key})"

_CHECKS = {
    "any": (lambda x: True, "a finite number"),
    "positive": (lambda x: x > 0, "positive"),
    "nonnegative": (lambda x: x >= 0, "non-negative"),
    "open01": (lambda x: 0 < x < 1, "in (0, 1)"),
    "open12": (lambda x: 1 < x < 2, "in (1, 2)"),
}


@dataclass(frozen=True)
class LeafInfo:
    """How a leaf is checked and documented. unit: SI unit of the value; kind: scalar | joint |
    int | str | bool; check: a key of the range checks (positive, nonnegative, open01, ...);
    choices: allowed strings (kind str); optional: None is allowed (meaning "derived", see doc);
    lo, hi: bounds of an int; doc: one line."""

    unit: str
    kind: str = "joint"
    check: str = "any"
    choices: tuple[str, ...] = ()
    optional: bool = False
    lo: float = -math.inf
    hi: float = math.inf
    doc: str = ""


def leaf(default, unit="1", kind="joint", check="any", doc="", choices=(), optional=False, lo=-math.inf, hi=math.inf):
    """A dataclass field that is a leaf of a parameter tree (see :class:`LeafInfo`)."""
    info = LeafInfo(unit, kind, check, tuple(choices), optional, lo, hi, doc)
    return field(default=default, metadata={"leaf": info})


def joint(values, unit, source) -> tuple[Param, ...]:
    """One Param per joint (a scalar is broadcast to both joints)."""
    if isinstance(values, (int, float)):
        values = (values,) * N_JOINTS
    return tuple(Param(float(v), unit, source) for v in values)


EXTEND_RULE = (
    "choice: the 2-joint Scorbot's value of joint 1 on joint 1 and of joint 2 on every other joint "
    "(the paper's scenario is for two joints)"
)


def extend_joints(values, n: int) -> list:
    """Per-joint values for n joints from a default written for the Scorbot's two (:data:`EXTEND_RULE`):
    one value is every joint's; two values on n != 2 joints become (v1, v2, v2, ...) (n = 1: v1);
    any other length is returned as given (the caller refuses a wrong length)."""
    vals = list(values)
    if len(vals) == n:
        return vals
    if len(vals) == 1:
        return vals * n
    if len(vals) == 2:
        return vals[:1] + vals[1:] * (n - 1) if n > 1 else vals[:1]
    return vals


def plain(value):
    """Plain value of a leaf: a tuple of Param -> list of values; a Param -> its value."""
    if isinstance(value, tuple) and value and isinstance(value[0], tuple):  # a map
        return {name: p.value for name, p in value}
    if isinstance(value, tuple):
        return [p.value for p in value]
    if isinstance(value, Param):
        return value.value
    return value


def _info(cls_or_obj, name) -> LeafInfo | None:
    for f in fields(cls_or_obj):
        if f.name == name:
            return f.metadata.get("leaf")
    return None


def _field_names(obj) -> list[str]:
    return [f.name for f in fields(obj)]


_UNIT_RE = re.compile(r"^\s*(\S+)\s+(.+?)\s*$")
_LIST_UNIT_RE = re.compile(r"^\s*(\[[^\[\]]*\])\s*(.*?)\s*$")


def _split_unit(raw):
    """'3 1/s' -> (3.0, '1/s'); '[3, 3] 1/s' -> ([3, 3], '1/s'); a number or list -> (it, None)."""
    if isinstance(raw, str):
        m = _LIST_UNIT_RE.match(raw)
        if m and m.group(2):
            from .inputs import load_json

            return load_json(m.group(1), "value"), m.group(2)
        m = _UNIT_RE.match(raw)
        if m:
            try:
                return float(m.group(1)), m.group(2)
            except ValueError:
                pass
    return raw, None


def _number(key, x, info: LeafInfo) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        if isinstance(x, str):
            try:
                x = float(x)
            except (ValueError, OverflowError):
                raise InputError(f"{key}: expected a number [{info.unit}], got {_r(x)}") from None
        else:
            raise InputError(f"{key}: expected a number [{info.unit}], got {_r(x)}")
    try:
        x = float(x)
    except OverflowError:  # an integer beyond the doubles (a 401-digit one)
        raise InputError(f"{key}: the integer {str(x)[:20]}... is beyond the range of a number [{info.unit}]") from None
    test, what = _CHECKS[info.check]
    if not math.isfinite(x) or not test(x):
        raise InputError(f"{key} must be {what} [{info.unit}], got {_r(x)}")
    return x


def _r(x, limit: int = 60) -> str:
    """repr of a value for a one-line message, elided past ``limit`` characters."""
    s = repr(x)
    return s if len(s) <= limit else s[:limit] + "..."


def get_leaf(obj, key: str):
    """The leaf value at a dotted ``key`` of a section (KeyError if there is none)."""
    head, _, rest = key.partition(".")
    if not is_dataclass(obj) or head not in _field_names(obj):
        raise KeyError(key)
    v = getattr(obj, head)
    return get_leaf(v, rest) if rest else v


def put_leaf(obj, key: str, value):
    """A copy of the section with the leaf at ``key`` replaced by ``value`` as is (no checks: for
    a value already checked, e.g. by :func:`set_key`, whose per-joint sources are to be kept)."""
    head, _, rest = key.partition(".")
    new = put_leaf(getattr(obj, head), rest, value) if rest else value
    return dataclasses.replace(obj, **{head: new})


def make_leaf(key: str, info: LeafInfo, raw, source: str):
    """Build the leaf value (Param or tuple of Param) from a raw value, checking kind, shape,
    unit and range."""
    raw, unit = _split_unit(raw)
    if unit is not None and unit != info.unit:
        raise InputError(f"{key}: unit '{unit}' given, the key's unit is '{info.unit}'")
    if raw is None or (isinstance(raw, str) and raw.lower() in ("none", "null", "auto") and info.kind != "str"):
        if not info.optional:
            raise InputError(f"{key} cannot be left unset")
        return None
    if info.kind == "joint":
        if isinstance(raw, str) and raw.strip().startswith("["):
            from .inputs import load_json

            try:
                raw = load_json(raw, key)
            except InputError as exc:
                raise InputError(f"{key}: expected a number or a list of numbers ({exc})") from None
        vals = raw if isinstance(raw, (list, tuple)) else [raw] * N_JOINTS
        if not 1 <= len(vals) <= MAX_JOINTS:
            raise InputError(
                f"{key}: expected a number or 1 to {MAX_JOINTS} values (one per joint) [{info.unit}], got {len(vals)}"
            )
        return tuple(Param(_number(key, v, info), info.unit, source) for v in vals)
    if info.kind == "scalar":
        return Param(_number(key, raw, info), info.unit, source)
    if info.kind == "int":
        try:
            v = int(raw) if not isinstance(raw, bool) and float(raw) == int(float(raw)) else None
        except (TypeError, ValueError, OverflowError):
            v = None
        if v is None or not (info.lo <= v <= info.hi):
            raise InputError(f"{key} must be an integer in [{info.lo:g}, {info.hi:g}], got {_r(raw)}")
        return Param(v, info.unit, source)
    if info.kind == "bool":
        if isinstance(raw, str) and raw.lower() in ("true", "false", "1", "0", "yes", "no"):
            raw = raw.lower() in ("true", "1", "yes")
        if not isinstance(raw, bool):
            raise InputError(f"{key} must be true or false, got {_r(raw)}")
        return Param(raw, info.unit, source)
    if info.kind == "str":
        if not isinstance(raw, str) or (info.choices and raw not in info.choices):
            what = f"one of {', '.join(info.choices)}" if info.choices else "a string"
            raise InputError(f"{key} must be {what}, got {_r(raw)}")
        return Param(raw, info.unit, source)
    raise AssertionError(info.kind)


def set_key(obj, key: str, raw, source: str | None = None, prefix: str = ""):
    """A copy of the section ``obj`` with the dotted ``key`` set from ``raw`` (a number, a list,
    a string, optionally with its unit: ``"3 1/s"``). Provenance: ``source`` or "choice: user"."""
    full = prefix + key
    source = source or USER.format(key=full)
    head, _, rest = key.partition(".")
    if not is_dataclass(obj) or head not in _field_names(obj):
        raise InputError(f"unknown key '{full}'" + _suggest(obj, head))
    info = _info(obj, head)
    cur = getattr(obj, head)
    if info is not None and info.kind == "map":
        where = prefix + head
        if not rest or "." in rest:
            raise InputError(f"'{where}' is a map; set '{where}.<name>'")
        entry = make_leaf(f"{where}.{rest}", dataclasses.replace(info, kind="scalar"), raw, source)
        entries = dict(cur)
        entries[rest] = entry
        return dataclasses.replace(obj, **{head: tuple(sorted(entries.items()))})
    if info is not None:
        if rest:
            raise InputError(f"unknown key '{full}': '{prefix + head}' is a value, not a section")
        return dataclasses.replace(obj, **{head: make_leaf(full, info, raw, source)})
    if not rest:
        raise InputError(f"'{full}' is a section; set one of its keys: {', '.join(_field_names(cur))}")
    return dataclasses.replace(obj, **{head: set_key(cur, rest, raw, source, prefix + head + ".")})


def _suggest(obj, head) -> str:
    if not is_dataclass(obj):
        return ""
    import difflib

    close = difflib.get_close_matches(head, _field_names(obj), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _leaf_to_json(v):
    if v is None:
        return None
    if isinstance(v, tuple) and (not v or isinstance(v[0], tuple)):  # a map: ((name, Param), ...)
        return {name: _leaf_to_json(p) for name, p in v}
    if isinstance(v, tuple):
        srcs = [p.source for p in v]
        return {"value": [p.value for p in v], "unit": v[0].unit, "source": srcs[0] if len(set(srcs)) == 1 else srcs}
    return {"value": v.value, "unit": v.unit, "source": v.source}


def to_dict(obj) -> dict:
    """The section as plain JSON types: {field: {"value", "unit", "source"} | section dict}."""
    out = {}
    for f in fields(obj):
        v = getattr(obj, f.name)
        if f.metadata.get("leaf") is not None:
            out[f.name] = _leaf_to_json(v)
        elif is_dataclass(v):
            out[f.name] = to_dict(v)
        else:
            out[f.name] = v
    return out


def from_dict(cls, d: dict, prefix: str = ""):
    """Rebuild a section of class ``cls`` from :func:`to_dict`'s output (missing keys keep the
    class defaults; unknown keys are refused)."""
    if not isinstance(d, dict):
        raise InputError(f"scenario section '{prefix.rstrip('.') or 'root'}' must be an object")
    names = {f.name: f for f in fields(cls)}
    unknown = sorted(set(d) - set(names))
    if unknown:
        raise InputError(f"unknown key '{prefix}{unknown[0]}' in scenario")
    kw = {}
    for name, v in d.items():
        f = names[name]
        info = f.metadata.get("leaf")
        key = prefix + name
        if info is not None:
            if v is None:
                kw[name] = make_leaf(key, info, None, "")
                continue
            if info.kind == "map":
                if not isinstance(v, dict):
                    raise InputError(f"{key}: expected an object {{name: {{value, unit, source}}}}")
                sub = dataclasses.replace(info, kind="scalar")
                entries = []
                for k2, v2 in sorted(v.items()):
                    if not isinstance(v2, dict) or "value" not in v2 or v2.get("unit", info.unit) != info.unit:
                        raise InputError(f"{key}.{k2}: expected {{'value', 'unit': '{info.unit}', 'source'}}")
                    entries.append((k2, make_leaf(f"{key}.{k2}", sub, v2["value"], str(v2.get("source", "")))))
                kw[name] = tuple(entries)
                continue
            if not isinstance(v, dict) or "value" not in v:
                raise InputError(f"{key}: expected {{'value', 'unit', 'source'}}, got {v!r}")
            if v.get("unit", info.unit) != info.unit:
                raise InputError(f"{key}: unit '{v.get('unit')}' given, the key's unit is '{info.unit}'")
            src = v.get("source", USER.format(key=key))
            if not (isinstance(src, str) or (isinstance(src, list) and all(isinstance(x, str) for x in src))):
                raise InputError(f"{key}: 'source' must be a string or one string per joint, got {_r(src)}")
            if isinstance(src, list):
                vals = v["value"] if isinstance(v["value"], list) else [v["value"]] * len(src)
                if len(src) != len(vals):
                    raise InputError(f"{key}: {len(vals)} values but {len(src)} sources")
                built = make_leaf(key, info, vals, "")
                kw[name] = tuple(Param(p.value, p.unit, str(s)) for p, s in zip(built, src, strict=True))
            else:
                kw[name] = make_leaf(key, info, v["value"], str(src))
        else:
            kw[name] = from_dict(type(getattr(cls(), name)), v, key + ".")
    return dataclasses.replace(cls(), **kw)


def keys(obj, prefix: str = "") -> Iterator[tuple[str, LeafInfo, object]]:
    """(dotted key, LeafInfo, current value) of every leaf of the section."""
    for f in fields(obj):
        v = getattr(obj, f.name)
        info = f.metadata.get("leaf")
        if info is not None:
            yield prefix + f.name, info, v
        elif is_dataclass(v):
            yield from keys(v, prefix + f.name + ".")
