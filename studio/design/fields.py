"""Parsers of a project file's fields: each checks one value and names it by
its path in the file ("strategy.points[1]") when it is bad. Shared by the
document and by every strategy's own reader."""

from __future__ import annotations

import numpy as np

from studio.design.errors import DesignError
from studio.design.limits import MAX_POINTS, finite_number
from studio.geometry.errors import shown

#: the largest integer a field may hold before its range is even checked
MAX_INT = 2**31


def known_keys(obj: dict, known, path: str) -> None:
    """Refuse keys of ``obj`` not in ``known`` (a misspelt optional key would
    silently keep its default)."""
    unknown = sorted(str(k) for k in set(obj) - set(known))
    if unknown:
        names = ", ".join(shown(k, 30) for k in unknown[:5])
        more = f", ... ({len(unknown)} in all)" if len(unknown) > 5 else ""
        raise DesignError(
            f"project file: {path} has unknown key(s) {names}{more} (known: {', '.join(known)})"
        )


def field(obj: dict, key: str, types, path: str):
    """``obj[key]``, which must be one of ``types`` (not a bool)."""
    if key not in obj:
        raise DesignError(f"project file: missing field {path}")
    value = obj[key]
    if not isinstance(value, types) or isinstance(value, bool):
        kinds = types if isinstance(types, tuple) else (types,)
        names = " or ".join({str: "a string", dict: "an object", list: "a list"}.get(t, t.__name__)
                            for t in kinds)
        raise DesignError(f"project file: {path} must be {names}, got {shown(value)}")
    return value


def num(obj: dict, key: str, path: str) -> float:
    """``obj[key]`` as a finite float."""
    if key not in obj:
        raise DesignError(f"project file: missing field {path}")
    return number(obj[key], path)


def number(value, path: str) -> float:
    """``value`` as a finite float (not a bool, not a string)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DesignError(f"project file: {path} must be a finite number, got {shown(value)}")
    try:
        return finite_number(value, path)
    except DesignError as exc:
        raise DesignError(f"project file: {path} must be a finite number, "
                          f"{str(exc).split(', ', 1)[-1]}") from None


def int_field(obj: dict, key: str, path: str) -> int:
    """``obj[key]`` as a small integer (not a bool)."""
    if key not in obj:
        raise DesignError(f"project file: missing field {path}")
    value = obj[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise DesignError(f"project file: {path} must be an integer, got {shown(value)}")
    if abs(value) > MAX_INT:
        raise DesignError(f"project file: {path} must be a small integer, got one of "
                          f"{value.bit_length()} bits")
    return value


def points(value, path: str):
    """A list of [y, z] (mm) as a tuple of pairs, or None."""
    if value is None:
        return None
    if not isinstance(value, list) or not value:
        raise DesignError(
            f"project file: {path} must be a list of [y, z] or null, got {shown(value)}"
        )
    if len(value) > MAX_POINTS:
        raise DesignError(
            f"project file: {path} has {len(value)} sample points, at most {MAX_POINTS}"
        )
    out = []
    for i, p in enumerate(value):
        if not isinstance(p, list) or len(p) != 2:
            raise DesignError(f"project file: {path}[{i}] must be [y, z], got {shown(p)}")
        out.append((number(p[0], f"{path}[{i}][0]"), number(p[1], f"{path}[{i}][1]")))
    return tuple(out)


def thickness(obj: dict, path: str):
    """``obj["thickness"]``: a rule string "Ls/<divisor>" or a value in mm."""
    if "thickness" not in obj:
        raise DesignError(f"project file: missing field {path}")
    value = obj["thickness"]
    if isinstance(value, str):
        return value
    return number(value, path)


def widths(value, path: str):
    """[w1, w2] as a pair of floats, or None."""
    if value is None:
        return None
    if not isinstance(value, list) or len(value) != 2:
        raise DesignError(f"project file: {path} must be [w1, w2] or null, got {shown(value)}")
    return (number(value[0], f"{path}[0]"), number(value[1], f"{path}[1]"))




def float_array(value, shape: tuple[int, ...], what: str, form: str) -> np.ndarray:
    """``value`` as a float array of ``shape`` (the design's cuts or widths:
    mm or dimensionless); DesignError naming ``what`` and the expected
    ``form`` for non-numbers, another shape or non-finite values."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DesignError(f"{what} must be {form} numbers, got {shown(value)}") from None
    if arr.shape != shape:
        raise DesignError(f"{what} must be {form}: shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise DesignError(f"{what} must be finite numbers, got {shown(value)}")
    return arr


def nested_tuples(arr: np.ndarray):
    """An array as nested tuples of floats (hashable design fields)."""
    if arr.ndim == 1:
        return tuple(float(v) for v in arr)
    return tuple(nested_tuples(a) for a in arr)
