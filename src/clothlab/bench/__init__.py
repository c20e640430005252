"""Benchmark suites that reproduce the seed documents' tables in simulation.

:data:`SUITES` maps a task's name to its suite (``clothlab bench <task>`` dispatches through
it): the suite's config dataclass (its command-line flags), the function that runs it and
returns JSON-ready results, and the function that formats those results as a table.
"""

from __future__ import annotations

import importlib
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from clothlab.serialization import git_revision

__all__ = ["SUITES", "Suite", "git_revision", "load_suites", "write_json"]


def write_json(results: dict, path: Path | None) -> None:
    """Writes a benchmark script's results as indented JSON to ``path``, or to standard output
    when ``path`` is ``None``."""
    text = json.dumps(results, indent=1)
    if path is None:
        sys.stdout.write(text + "\n")
    else:
        Path(path).write_text(text)


@dataclass(frozen=True)
class Suite:
    """A benchmark suite.

    Attributes:
        config: The dataclass of its settings (``json`` and ``progress`` among them).
        run: ``run(config) -> results`` (JSON-ready dict).
        table: ``table(config, results) -> rich.table.Table``.
        tasks: The tasks (``Task.name``) whose registered policies it evaluates.
    """

    config: type
    run: Callable[[Any], dict]
    table: Callable[[Any, dict], Any]
    tasks: tuple[str, ...]


#: ``clothlab bench <name>``: the module holding each task's ``SUITE``.
SUITES: dict[str, str] = {
    "flatten": "clothlab.bench.flatten",
    "fling": "clothlab.bench.fling",
    "fold": "clothlab.bench.fold",
    "keypoints": "clothlab.bench.keypoints",
    "tiago-fold": "clothlab.bench.tiago_fold",
    "towel-pipeline": "clothlab.bench.towel_pipeline",
    "pick": "clothlab.bench.pick",
    "unfold-air": "clothlab.bench.unfold_air",
}


def load_suites() -> dict[str, Suite]:
    """Every registered suite, by name."""
    return {name: importlib.import_module(module).SUITE for name, module in SUITES.items()}
