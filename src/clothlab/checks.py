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


def require_range(name: str, value: float, low: float, high: float, unit: str) -> None:
    """Raises ``ValueError`` naming the field and its unit unless ``low <= value <= high``."""
    if not (isinstance(value, int | float) and math.isfinite(value) and low <= value <= high):
        raise ValueError(f"{name} must lie in [{low:g}, {high:g}] {unit}, got {value!r}")


def require_at_least(name: str, value: float, low: float, unit: str) -> None:
    """Raises ``ValueError`` naming the field and its unit unless ``value`` is a finite
    number at or above ``low``."""
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= low):
        raise ValueError(f"{name} must be a finite number >= {low:g} {unit}, got {value!r}")


def require_above(name: str, value: float, low: float, unit: str) -> None:
    """Raises ``ValueError`` naming the field and its unit unless ``value`` is a finite
    number above ``low``."""
    if not (isinstance(value, int | float) and math.isfinite(value) and value > low):
        raise ValueError(f"{name} must be a finite number > {low:g} {unit}, got {value!r}")


def require_count(name: str, value: int, least: int) -> None:
    """Raises ``ValueError`` unless ``value`` is an integer (not a bool) >= ``least``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")


def require_fields(
    obj, *, positive: tuple[str, ...] = (), non_negative: tuple[str, ...] = ()
) -> None:
    """Checks the named fields of a dataclass instance."""
    for name in positive:
        require_positive(name, getattr(obj, name))
    for name in non_negative:
        require_non_negative(name, getattr(obj, name))


def require_flag(flag: str, ok: bool, requirement: str, value) -> None:
    """Raises ``ValueError("--flag <requirement>, got <value>")`` unless ``ok`` (CLI configs
    validate in ``__post_init__``, so bad arguments fail before any work starts)."""
    if not ok:
        raise ValueError(f"--{flag} {requirement}, got {value!r}")


def require_writable(flag: str, path) -> None:
    """Raises ``ValueError`` naming ``--flag`` unless ``path`` ('-' for standard output, or a
    file whose folder exists or can be created) can be written."""
    import os
    from pathlib import Path

    if path is None or str(path) == "-":
        return
    target = Path(path)
    if target.is_dir():
        raise ValueError(f"--{flag} {target} is a directory; give a file path")
    folder = target.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        raise ValueError(f"--{flag} {target} cannot be written (no writable folder {folder})")
    if target.exists() and not os.access(target, os.W_OK):
        raise ValueError(f"--{flag} {target} cannot be written (permission denied)")


_DEFERRED = __import__("contextvars").ContextVar("clothlab_deferred_validation", default=False)


class CommandConfig:
    """Base of the command-line configs: ``validate()`` runs in ``__post_init__``.

    While the command line is parsed (:func:`deferred_validation`), validation waits, so that
    the CLI can run it itself and report a bad flag in one line instead of the parser's box.
    """

    def __post_init__(self) -> None:
        if not _DEFERRED.get():
            self.validate()

    def validate(self) -> None:
        """Raises ``ValueError`` naming the flag of the first bad setting."""


def deferred_validation():
    """A context in which :class:`CommandConfig` objects skip validation when built."""
    from contextlib import contextmanager

    @contextmanager
    def context():
        token = _DEFERRED.set(True)
        try:
            yield
        finally:
            _DEFERRED.reset(token)

    return context()
