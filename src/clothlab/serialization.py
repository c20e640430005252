"""Turning configs (nested dataclass dicts) into JSON-ready values, and the git revision that
results record."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path


def cache_root() -> Path:
    """clothlab's cache folder: ``$CLOTHLAB_CACHE``, else ``~/.cache/clothlab``."""
    return Path(os.environ.get("CLOTHLAB_CACHE") or Path.home() / ".cache" / "clothlab")


def jsonable(value):
    """``value`` with tuples as lists and anything not JSON-native as its ``str``."""
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, float | int | str | bool) or value is None:
        return value
    return str(value)


def git_revision() -> str:
    """The current commit (with ``-dirty`` for uncommitted changes), or ``unknown``."""
    root = Path(__file__).resolve().parents[2]
    try:
        revision = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
            timeout=5,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
        return revision + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def write_results(results: dict, target: str | None, console=None) -> None:
    """Writes JSON results to ``target``: a file path (folders created), ``"-"`` for standard
    output, or ``None`` for nowhere; says where on ``console`` (a rich console) if given."""
    import json
    import sys

    if target == "-":
        json.dump(results, sys.stdout, indent=2)
        sys.stdout.write("\n")
    elif target:
        Path(target).parent.mkdir(parents=True, exist_ok=True)
        Path(target).write_text(json.dumps(results, indent=2))
        if console is not None:
            console.print(f"wrote {target}")


def machine() -> dict:
    """The CPU a result was measured on (floating-point results depend on its vector width)."""
    import os
    import platform

    model, flags = platform.processor() or "unknown", set()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name") and model in ("unknown", ""):
                model = line.split(":", 1)[1].strip()
            elif line.startswith("flags"):
                flags = set(line.split(":", 1)[1].split())
    except OSError:
        pass
    simd = "avx512" if "avx512f" in flags else "avx2" if "avx2" in flags else platform.machine()
    return {"cpu": model, "simd": simd, "cores": os.cpu_count(), "system": platform.system()}
