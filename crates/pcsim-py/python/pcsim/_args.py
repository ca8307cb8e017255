"""How the public functions take a scenario: a path, a TOML text, a dict or nothing, and
overrides as a dict ``{"train.speed_kmh": 250}`` or a list of ``"KEY=VALUE"`` strings."""

from __future__ import annotations

import math
import os
from typing import Any, List, Mapping, Optional, Sequence, Tuple, Union

from ._errors import ScenarioError

ScenarioLike = Union[None, str, "os.PathLike[str]", Mapping[str, Any]]
OverridesLike = Union[None, Mapping[str, Any], Sequence[str]]


def toml_value(v: Any, key: str = "value") -> str:
    """A Python value as a TOML value (the VALUE of ``--set KEY=VALUE``)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, Mapping):
        inner = ", ".join(f"{_toml_key(k)} = {toml_value(x, f'{key}.{k}')}" for k, x in v.items())
        return "{" + inner + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x, key) for x in v) + "]"
    try:  # NumPy scalars and other numbers
        import numbers

        if isinstance(v, numbers.Integral):
            return str(int(v))
        if isinstance(v, numbers.Real):
            return toml_value(float(v), key)
    except Exception:  # pragma: no cover
        pass
    raise ScenarioError(
        f"scenario field `{key}` = {v!r} is out of range: a bool, number, string, list or table",
        key,
        repr(v),
        "a bool, number, string, list or table",
    )


def _toml_string(s: str) -> str:
    out = ['"']
    for ch in s:
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _toml_key(k: Any) -> str:
    k = str(k)
    if k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k):
        return k
    return _toml_string(k)


def _flatten(prefix: str, d: Mapping[str, Any], out: List[Tuple[str, str]]) -> None:
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            _flatten(key + ".", v, out)
        else:
            out.append((key, toml_value(v, key)))


def overrides_list(overrides: OverridesLike) -> List[Tuple[str, str]]:
    """Overrides as (KEY, VALUE) pairs, in order. A str value is passed as the command line
    would take it (``"pid"``, ``"[1, 2]"``); other values are written as TOML."""
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        out: List[Tuple[str, str]] = []
        for k, v in overrides.items():
            if isinstance(v, Mapping):
                _flatten(f"{k}.", v, out)
            elif isinstance(v, str):
                out.append((str(k), v))
            else:
                out.append((str(k), toml_value(v, str(k))))
        return out
    if isinstance(overrides, str):
        overrides = [overrides]
    out = []
    for i, a in enumerate(overrides):
        if isinstance(a, tuple) and len(a) == 2:
            out.append((str(a[0]).strip(), a[1] if isinstance(a[1], str) else toml_value(a[1])))
            continue
        if not isinstance(a, str) or "=" not in a:
            raise ScenarioError(
                f"overrides[{i}] = {a!r} is out of range: KEY=VALUE, e.g. \"catenary.spans=30\"",
                f"overrides[{i}]",
                repr(a),
                'KEY=VALUE, e.g. "catenary.spans=30"',
            )
        k, v = a.split("=", 1)
        out.append((k.strip(), v.strip()))
    return out


def resolve(
    scenario: ScenarioLike, overrides: OverridesLike
) -> Tuple[Optional[str], Optional[str], List[Tuple[str, str]]]:
    """(path, text, overrides) of a scenario argument: a path (``str`` or ``os.PathLike``)
    to a TOML file, TOML text (a ``str`` with a newline or an ``=``), a dict (the file's tables
    as nested dicts, or dotted keys), or ``None`` for the defaults."""
    sets = overrides_list(overrides)
    if scenario is None:
        return None, None, sets
    if isinstance(scenario, os.PathLike):
        return os.fspath(scenario), None, sets
    if isinstance(scenario, str):
        if "\n" in scenario or "=" in scenario or not scenario.strip():
            return None, scenario, sets
        return scenario, None, sets
    if isinstance(scenario, Mapping):
        base: List[Tuple[str, str]] = []
        _flatten("", scenario, base)
        return None, None, base + sets
    raise ScenarioError(
        f"scenario = {scenario!r} is out of range: a TOML file path, TOML text, a dict or None",
        "scenario",
        repr(scenario),
        "a TOML file path, TOML text, a dict or None",
    )
