"""Numba's cache folder for the solver, keyed by the solver's source code.

Why: numba revalidates a cached kernel by the modification time of the file that defines it,
not of the files whose functions it compiles in. Editing ``thin_contact.py`` in a checkout
left the cached ``simulate_env`` of ``kernels.py`` running the old contact code, silently.
Keying the cache folder by a hash of every solver source makes any edit compile afresh. A
``NUMBA_CACHE_DIR`` set by the user is respected (and then that caveat applies).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba


def source_key() -> str:
    """A short hash of the solver's Python sources."""
    digest = hashlib.sha256()
    for path in sorted(Path(__file__).resolve().parent.glob("*.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_folder() -> Path:
    """``$CLOTHLAB_CACHE/numba/<source key>`` (default ``~/.cache/clothlab``)."""
    root = Path(os.environ.get("CLOTHLAB_CACHE") or Path.home() / ".cache" / "clothlab")
    return root / "numba" / source_key()


if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = str(cache_folder())
