"""Sets of initial states, generated from a seed and cached on disk.

A start set is identified by the cloth spec, the kind of start, the generator and solver
settings, the seed and the clothlab version. It is stored as one ``.npz`` file (arrays) plus a
``.json`` file (the identity, human-readable) in the cache directory, ``$CLOTHLAB_CACHE`` or
``~/.cache/clothlab``, so benchmarks reuse exactly the same starts. Files are written to a
temporary name and renamed, so an interrupted generation never leaves a half-written set.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clothlab import __version__
from clothlab.cloth.spec import ClothSpec
from clothlab.progress import progress_bar
from clothlab.scenes.generators import (
    GENERATOR_VERSION,
    START_KINDS,
    StartConfig,
    generate_batch,
)
from clothlab.serialization import jsonable
from clothlab.sim import SimConfig

FORMAT_VERSION = 1


@dataclass(frozen=True, eq=False)
class StartSet:
    """Generated initial states of one cloth.

    Attributes:
        positions: Particle positions [m], shape (count, num_particles, 3).
        held_particles: Particle held by the gripper in hanging starts, else -1, shape (count,).
        identity: What the set was generated from (cloth, kind, seed, settings, version).
    """

    positions: np.ndarray
    held_particles: np.ndarray
    identity: dict

    def __len__(self) -> int:
        return int(self.positions.shape[0])


def cache_dir() -> Path:
    """Where start sets are cached: ``$CLOTHLAB_CACHE`` or ``~/.cache/clothlab``."""
    return Path(os.environ.get("CLOTHLAB_CACHE", Path.home() / ".cache" / "clothlab"))


def start_identity(
    cloth: ClothSpec, kind: str, seed: int, config: StartConfig, sim_config: SimConfig
) -> dict:
    """The JSON-serializable identity of a start set (without its size)."""
    return {
        "format": FORMAT_VERSION,
        "clothlab": __version__,
        "generator_version": GENERATOR_VERSION,
        "cloth": jsonable(dataclasses.asdict(cloth)),
        "kind": kind,
        "seed": int(seed),
        "generator": jsonable(dataclasses.asdict(config)),
        "solver": jsonable(dataclasses.asdict(sim_config)),
    }


def generate_starts(
    cloth: ClothSpec,
    kind: str,
    count: int,
    seed: int = 0,
    *,
    config: StartConfig | None = None,
    sim_config: SimConfig | None = None,
    batch_size: int = 16,
    progress: bool = False,
) -> StartSet:
    """Generates ``count`` starts without touching the cache.

    Args:
        cloth: The cloth.
        kind: One of ``"flat"``, ``"crumpled"``, ``"wrapped"``, ``"folded"``, ``"hanging"``.
        count: Number of starts.
        seed: Seed of the set; start ``i`` depends only on ``(seed, i)``.
        config: Generator parameters.
        sim_config: Solver settings.
        batch_size: Starts simulated together (parallel over environments).
        progress: Show a progress bar.
    """
    if kind not in START_KINDS:
        raise ValueError(f"unknown start kind {kind!r}; choose one of {START_KINDS}")
    config = config or StartConfig()
    if int(count) != count or count < 1:
        raise ValueError(f"count must be a positive integer, got {count!r}")
    sim_config = sim_config or SimConfig()
    positions, held = [], []
    chunks = [np.arange(s, min(s + batch_size, count)) for s in range(0, count, batch_size)]
    with progress_bar(progress, f"generating {count} {kind} starts", count) as advance:
        for indices in chunks:
            states = generate_batch(cloth, kind, indices, seed, config, sim_config)
            positions.append(states.positions)
            held.append(states.held_particles)
            advance(len(indices))
    identity = start_identity(cloth, kind, seed, config, sim_config)
    return StartSet(np.concatenate(positions), np.concatenate(held), identity)


def load_starts(
    cloth: ClothSpec,
    kind: str,
    count: int,
    seed: int = 0,
    *,
    config: StartConfig | None = None,
    sim_config: SimConfig | None = None,
    directory: Path | str | None = None,
    progress: bool = True,
) -> StartSet:
    """Returns ``count`` starts from the cache, generating (and caching) any that are missing.

    A cached set with more starts than asked for is reused (its first ``count``): start ``i``
    does not depend on the set size.
    """
    sim_config = sim_config or SimConfig()
    config = config or StartConfig()
    identity = start_identity(cloth, kind, seed, config, sim_config)
    key = hashlib.sha1(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:16]
    folder = Path(directory) if directory is not None else cache_dir()
    path = folder / f"starts-{kind}-{key}.npz"
    if path.is_file():
        cached = _read(path, identity)
        if cached is not None and len(cached) >= count:
            return StartSet(cached.positions[:count], cached.held_particles[:count], identity)
    starts = generate_starts(
        cloth, kind, count, seed, config=config, sim_config=sim_config, progress=progress
    )
    folder.mkdir(parents=True, exist_ok=True)
    _write(path, starts)
    return starts


def _read(path: Path, identity: dict) -> StartSet | None:
    """A cached set, or ``None`` if the file is unreadable or belongs to another identity."""
    try:
        with np.load(path, allow_pickle=False) as data:
            stored = json.loads(str(data["identity"]))
            if stored != json.loads(json.dumps(identity)):
                return None
            return StartSet(data["positions"], data["held_particles"], stored)
    except (OSError, ValueError, KeyError):
        return None


def _write(path: Path, starts: StartSet) -> None:
    temporary = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
    np.savez_compressed(
        temporary,
        positions=starts.positions,
        held_particles=starts.held_particles,
        identity=json.dumps(starts.identity, sort_keys=True),
    )
    os.replace(temporary, path)
    path.with_suffix(".json").write_text(json.dumps(starts.identity, indent=2, sort_keys=True))
