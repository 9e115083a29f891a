"""One input layer for every text the toolkit reads as data: scenario files (JSON), study specs
(TOML), ``--set`` values, run records' meta (JSON) and a study store's ``study.json``.

Before a parsed value is used, it is checked here, and anything wrong is one
:class:`~toolkit.errors.InputError` line:

* **size**: at most ``max_bytes`` of text (callers read at most that much);
* **nesting depth**: at most ``max_depth`` levels of lists and objects, counted *before* parsing
  for JSON (so that a 5000-deep list never reaches the recursive parser) and on the parsed tree
  for TOML (``tomllib`` recursing too deep is caught as well);
* **numbers**: integers within ±:data:`MAX_INT` (a 401-digit integer is refused by its digit
  count, before ``int()``); floats finite (``1e999``, ``NaN``, ``Infinity`` refused);
* **duplicate keys** in a JSON object refused (``json`` would keep the last silently; TOML forbids
  them itself);
* **strings** at most :data:`MAX_STRING` characters; object keys strings.

Shapes and types beyond that (an object where a section is expected, a string where a law's name
is) are checked where the value is used, with :func:`expect_object` and :func:`expect_str`.

``tomllib`` is Python 3.11+; on 3.10 the same parser is the ``tomli`` package.
"""

from __future__ import annotations

import json
import math
import re

from .errors import InputError

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10 (pyproject: tomli; python_version < "3.11")
    import tomli as tomllib

__all__ = [
    "MAX_DEPTH",
    "MAX_INT",
    "MAX_STRING",
    "MAX_TEXT_BYTES",
    "check_tree",
    "expect_object",
    "expect_str",
    "json_depth",
    "load_json",
    "load_toml",
    "parse_set_value",
    "tomllib",
]

MAX_DEPTH = 32  # choice: nesting of a scenario or a spec (a scenario has 4 levels, a record's meta ~6)
MAX_INT = 2**63 - 1  # choice: the int64 range (a step count, a seed, a substep count all fit)
MAX_STRING = 65_536  # choice: characters of one string (a path, a source note)
MAX_TEXT_BYTES = 4 * 2**20  # choice: 4 MiB of text (a scenario is ~10 kB)
_MAX_INT_DIGITS = len(str(MAX_INT))

_STRING = re.compile(r'"(?:[^"\\]|\\.)*"', re.DOTALL)


def json_depth(text: str) -> int:
    """Deepest nesting of ``[`` and ``{`` in a JSON text (strings skipped), without parsing it."""
    stripped = _STRING.sub('""', text)
    depth = deepest = 0
    for ch in re.findall(r"[\[\]{}]", stripped):
        depth += 1 if ch in "[{" else -1
        deepest = max(deepest, depth)
    return deepest


def _pairs(what):
    def hook(pairs):
        out = {}
        for k, v in pairs:
            if k in out:
                raise InputError(f"{what}: duplicate key {_show(k)} in one object (which one is meant is ambiguous)")
            out[k] = v
        return out

    return hook


def _int(what):
    def parse(s: str) -> int:
        digits = len(s.lstrip("-"))
        if digits > _MAX_INT_DIGITS or abs(int(s)) > MAX_INT:
            raise InputError(f"{what}: the integer {_show(s)} ({digits} digits) is outside ±{MAX_INT} (int64)")
        return int(s)

    return parse


def _float(what):
    def parse(s: str) -> float:
        x = float(s)
        if not math.isfinite(x):
            raise InputError(f"{what}: the number {_show(s)} overflows a double (not finite)")
        return x

    return parse


def _constant(what):
    def parse(name: str):
        raise InputError(f"{what}: non-finite number {name} (JSON has none; write a finite number)")

    return parse


def _show(s, limit: int = 40) -> str:
    s = str(s)
    return repr(s) if len(s) <= limit else repr(s[:limit]) + "..."


def load_json(text: str, what: str, *, max_depth: int = MAX_DEPTH, max_bytes: int = MAX_TEXT_BYTES):
    """Parse a JSON text and check it (module docstring); ``what`` names it in the error line."""
    if not isinstance(text, str):
        raise InputError(f"{what}: expected text, got {type(text).__name__}")
    if len(text) > max_bytes:
        raise InputError(f"{what}: {len(text)} characters, more than the limit of {max_bytes}")
    depth = json_depth(text)
    if depth > max_depth:
        raise InputError(f"{what}: nested {depth} levels deep, more than the limit of {max_depth}")
    try:
        value = json.loads(
            text,
            object_pairs_hook=_pairs(what),
            parse_int=_int(what),
            parse_float=_float(what),
            parse_constant=_constant(what),
        )
    except (ValueError, RecursionError) as exc:
        raise InputError(f"{what}: not valid JSON ({' '.join(str(exc).split())})") from None
    check_tree(value, what, max_depth)
    return value


def load_toml(text: str, what: str, *, max_depth: int = MAX_DEPTH, max_bytes: int = MAX_TEXT_BYTES) -> dict:
    """Parse a TOML text and check it (module docstring); ``what`` names it in the error line."""
    if not isinstance(text, str):
        raise InputError(f"{what}: expected text, got {type(text).__name__}")
    if len(text) > max_bytes:
        raise InputError(f"{what}: {len(text)} characters, more than the limit of {max_bytes}")
    try:
        value = tomllib.loads(text)
    except RecursionError:
        raise InputError(f"{what}: nested more than the limit of {max_depth} levels deep") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{what}: not valid TOML ({' '.join(str(exc).split())})") from None
    check_tree(value, what, max_depth)
    return value


def check_tree(value, what: str, max_depth: int = MAX_DEPTH) -> None:
    """Refuse (one line) a parsed tree deeper than ``max_depth``, an integer outside ±MAX_INT, a
    non-finite float, a string longer than MAX_STRING or a value of a type JSON/TOML do not have
    as data (TOML dates and times are refused: no key takes one). Iterative: no recursion."""
    stack = [(value, 0, "")]
    while stack:
        v, depth, at = stack.pop()
        where = f"{what}{' at ' + at if at else ''}"
        if isinstance(v, (dict, list)):
            if depth >= max_depth:
                raise InputError(f"{where}: nested more than the limit of {max_depth} levels deep")
            if isinstance(v, dict):
                for k, x in v.items():
                    if not isinstance(k, str):
                        raise InputError(f"{where}: an object key must be a string, got {k!r}")
                    stack.append((x, depth + 1, f"{at}.{k}" if at else k))
            else:
                stack.extend((x, depth + 1, f"{at}[{i}]") for i, x in enumerate(v))
        elif isinstance(v, bool) or v is None:
            continue
        elif isinstance(v, int):
            if abs(v) > MAX_INT:
                raise InputError(f"{where}: an integer of {len(str(abs(v)))} digits is outside ±{MAX_INT} (int64)")
        elif isinstance(v, float):
            if not math.isfinite(v):
                raise InputError(f"{where}: non-finite number {v!r}")
        elif isinstance(v, str):
            if len(v) > MAX_STRING:
                raise InputError(f"{where}: a string of {len(v)} characters, more than the limit of {MAX_STRING}")
        else:
            raise InputError(f"{where}: a {type(v).__name__} value is not accepted here (numbers, strings, lists)")


def parse_set_value(text: str, key: str = "--set"):
    """A ``--set KEY=VALUE`` value: JSON when it is JSON (numbers, lists, objects, true/false,
    null), checked as :func:`load_json` does; anything else is the string itself (a law's name,
    a path, a number with its unit such as ``3 1/s`` or ``[3, 3] 1/s``)."""
    what = f"--set {key}"
    try:
        json.loads(text, parse_int=str, parse_float=str, parse_constant=str)  # syntax only (no number limits)
    except RecursionError:
        pass  # deep: load_json refuses it by its depth
    except ValueError:
        return text  # not JSON: the string itself (a joint list is parsed by load_json where it is used)
    return load_json(text, what)


def expect_object(value, what: str) -> dict:
    """``value`` if it is a JSON object, else one line saying what it is."""
    if not isinstance(value, dict):
        raise InputError(f"{what} must be an object {{...}}, got {_kind(value)}")
    return value


def expect_str(value, what: str, choices=()) -> str:
    """``value`` if it is a string (one of ``choices`` when given), else one line."""
    if not isinstance(value, str) or (choices and value not in choices):
        opts = f"one of {', '.join(choices)}" if choices else "a string"
        raise InputError(f"{what} must be {opts}, got {_kind(value)}")
    return value


def _kind(value) -> str:
    if isinstance(value, str):
        return _show(value)
    if isinstance(value, (dict, list)):
        return f"{'an object' if isinstance(value, dict) else 'a list'} {_show(json.dumps(value))}"
    text = repr(value)
    return f"{type(value).__name__} {text if len(text) <= 40 else text[:40] + '...'}"
