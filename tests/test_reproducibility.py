"""Benchmark numbers must not depend on the CPU's vector width.

Each check runs the same job twice in fresh processes, once as this machine runs it and once
with numpy, OpenBLAS and numba's compiled solver restricted to AVX2 code (on an AVX-512 CPU
those are different code paths; elsewhere the check is weaker but still valid), and requires
bit-identical results.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys

import pytest

#: Makes numpy and OpenBLAS take their AVX2 paths on an AVX-512 machine (no effect elsewhere).
NARROW_SIMD = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
    "OPENBLAS_CORETYPE": "Haswell",
}
if platform.machine().lower() in ("x86_64", "amd64"):
    NARROW_SIMD["NUMBA_CPU_NAME"] = "haswell"  # the solver compiled for an AVX2 CPU

START_HASH = """
import hashlib
from clothlab.cloth import make_cloth
from clothlab.scenes import generate_starts, start_config_for
digest = hashlib.sha256()
cases = [("pentagon-0.35", "wrapped"), ("tshirt", "crumpled"), ("square-0.5", "hanging")]
for cloth, kind in cases:
    starts = generate_starts(make_cloth(cloth), kind, indices=[0], config=start_config_for(cloth))
    digest.update(starts.positions.tobytes())
print(digest.hexdigest())
"""


@pytest.fixture(scope="module")
def narrow_env(tmp_path_factory) -> dict:
    """The narrow-SIMD environment, with its own solver cache (numba caches per CPU name,
    but a separate directory keeps the user's cache untouched)."""
    return {**NARROW_SIMD, "CLOTHLAB_CACHE": str(tmp_path_factory.mktemp("narrow-cache"))}


def _run(args: list[str], extra_env: dict) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *args],
        env={**os.environ, **extra_env},
        check=True,
        capture_output=True,
        text=True,
        timeout=900,
    )


def _demo_steps(out, extra_env: dict) -> list[float]:
    _run(["-m", "clothlab.cli", "demo", "--out", str(out), "--no-fling"], extra_env)
    metrics = json.loads((out / "metrics.json").read_text())
    return [step["coverage"] for step in metrics["steps"]]


def test_start_generation_is_identical_on_narrower_simd(narrow_env):
    """Generated start sets (a wrapped pentagon, a crumpled T-shirt, a hanging towel) are bit
    for bit the same: nothing in generation may depend on the vector width (numpy's power,
    exp and log, its sort's tie order and the solver's fast-math flags all did)."""
    wide = _run(["-c", START_HASH], {}).stdout.split()[-1]
    narrow = _run(["-c", START_HASH], narrow_env).stdout.split()[-1]
    assert narrow == wide


def test_the_demo_episode_is_identical_on_narrower_simd(tmp_path, narrow_env):
    """The demo (start from a shipped set, BC policy, carry motions) gives the very same
    episode, bit for bit, not approximately."""
    wide = _demo_steps(tmp_path / "wide", {})
    narrow = _demo_steps(tmp_path / "narrow", narrow_env)
    assert narrow == wide
