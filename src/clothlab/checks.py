"""Argument checks for the ``__post_init__`` of specs and configs: errors name the field."""

from __future__ import annotations

import math


def require_positive(name: str, value: float) -> None:
    """Raises ``ValueError`` unless ``value`` is a finite number above 0."""
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")


def require_non_negative(name: str, value: float) -> None:
    """Raises ``ValueError`` unless ``value`` is a finite number at or above 0."""
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be a non-negative finite number, got {value!r}")


def require_fields(
    obj, *, positive: tuple[str, ...] = (), non_negative: tuple[str, ...] = ()
) -> None:
    """Checks the named fields of a dataclass instance."""
    for name in positive:
        require_positive(name, getattr(obj, name))
    for name in non_negative:
        require_non_negative(name, getattr(obj, name))
