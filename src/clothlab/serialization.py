"""Turning configs (nested dataclass dicts) into JSON-ready values."""

from __future__ import annotations


def jsonable(value):
    """``value`` with tuples as lists and anything not JSON-native as its ``str``."""
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, float | int | str | bool) or value is None:
        return value
    return str(value)
