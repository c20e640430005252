"""Benchmark numbers must not depend on the CPU's vector width (issue 10, first part)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

#: Makes numpy and OpenBLAS take their AVX2 paths on an AVX-512 machine (no effect elsewhere).
NARROW_SIMD = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
    "OPENBLAS_CORETYPE": "Haswell",
}


def _demo_steps(out, extra_env: dict) -> list[float]:
    env = {**os.environ, **extra_env}
    subprocess.run(
        [sys.executable, "-m", "clothlab.cli", "demo", "--out", str(out), "--no-fling"],
        env=env,
        check=True,
        capture_output=True,
        timeout=600,
    )
    metrics = json.loads((out / "metrics.json").read_text())
    return [step["coverage"] for step in metrics["steps"]]


@pytest.mark.parametrize("extra_env", [NARROW_SIMD], ids=["avx2-numpy-and-blas"])
def test_the_demo_episode_is_identical_with_narrower_numpy_and_blas_paths(tmp_path, extra_env):
    """The demo starts from a shipped start set and must give the very same episode when
    numpy and OpenBLAS run their narrower SIMD code (bit for bit, not approximately)."""
    wide = _demo_steps(tmp_path / "wide", {})
    narrow = _demo_steps(tmp_path / "narrow", extra_env)
    assert narrow == wide
