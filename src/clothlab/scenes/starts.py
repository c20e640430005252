"""Sets of initial states, generated from a seed and cached on disk, start by start.

A start set is identified by the cloth spec, the kind of start, the generator and solver
settings, the seed and the clothlab version; start ``i`` depends only on that identity and
``i``. The cache (``$CLOTHLAB_CACHE`` or ``~/.cache/clothlab``) holds, per identity, one
``.npz`` file with the starts generated so far (their indices, positions, held particles and
a SHA-256 of those arrays) and a ``.json`` sidecar (the identity, the indices and the same
hash, human-readable). Only the indices asked for are generated, so start 7771 costs what
start 0 costs.

A cache file that cannot be trusted (unreadable, truncated, a bad checksum, the wrong
identity or shape, NaN, positions off the table, a sidecar that disagrees) is regenerated
with a warning, never returned and never a crash. Files are written to a temporary name and
renamed, so an interrupted generation never leaves a half-written set.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clothlab import __version__
from clothlab.cloth.mesh import build_mesh
from clothlab.cloth.spec import ClothSpec
from clothlab.progress import progress_bar
from clothlab.scenes.generators import (
    GENERATOR_VERSION,
    START_KINDS,
    StartConfig,
    generate_batch,
)
from clothlab.serialization import cache_root, jsonable
from clothlab.sim import SimConfig

FORMAT_VERSION = 2
#: Starts simulated together when generating (parallel over environments).
BATCH_SIZE = 16
#: How far below the table a resting particle may lie [m] before a file is distrusted.
_BELOW_TABLE = 0.005
#: Extra horizontal reach allowed around the cloth's own size [m].
_REACH_MARGIN = 0.5


@dataclass(frozen=True, eq=False)
class StartSet:
    """Generated initial states of one cloth.

    Attributes:
        positions: Particle positions [m], shape (count, num_particles, 3).
        held_particles: Particle held by the gripper in hanging starts, else -1, shape (count,).
        identity: What the set was generated from (cloth, kind, seed, settings, version).
        indices: Index of each start in its set, shape (count,).
    """

    positions: np.ndarray
    held_particles: np.ndarray
    identity: dict
    indices: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.positions.shape[0])


#: Start sets the benchmarks use, shipped with the package so that a benchmark starts from the
#: same states on every machine (generating them depends on the CPU's vector width, and chaotic
#: drops amplify one ulp into another start). Read-only; checked like any cache file.
SHIPPED_STARTS = Path(__file__).resolve().parents[1] / "assets" / "starts"


def cache_dir() -> Path:
    """Where start sets are cached: ``$CLOTHLAB_CACHE`` or ``~/.cache/clothlab``."""
    return cache_root()


# Material fields added after the shipped start sets were made, with the value they were made
# with: left out of the identity at that value, so that those sets (and every user's cache) still
# match. A set made with another value has its own identity.
LATER_MATERIAL_FIELDS = {"compression_ratio": 1.0}


def start_identity(
    cloth: ClothSpec, kind: str, seed: int, config: StartConfig, sim_config: SimConfig
) -> dict:
    """The JSON-serializable identity of a start set (without its size)."""
    spec = dataclasses.asdict(cloth)
    for name, value in LATER_MATERIAL_FIELDS.items():
        if spec["material"].get(name) == value:
            del spec["material"][name]
    return {
        "format": FORMAT_VERSION,
        "clothlab": __version__,
        "generator_version": GENERATOR_VERSION,
        "cloth": jsonable(spec),
        "kind": kind,
        "seed": int(seed),
        "generator": jsonable(dataclasses.asdict(config)),
        "solver": jsonable(dataclasses.asdict(sim_config)),
    }


def _as_indices(indices) -> np.ndarray:
    array = np.atleast_1d(np.asarray(indices))
    if array.ndim != 1 or array.size == 0 or array.dtype.kind not in "iu":
        raise ValueError(f"start indices must be a non-empty list of integers, got {indices!r}")
    if np.any(array < 0):
        raise ValueError(f"start indices must be >= 0, got {array.tolist()}")
    return array.astype(np.int64)


def generate_starts(
    cloth: ClothSpec,
    kind: str,
    count: int | None = None,
    seed: int = 0,
    *,
    indices=None,
    config: StartConfig | None = None,
    sim_config: SimConfig | None = None,
    batch_size: int = BATCH_SIZE,
    progress: bool = False,
) -> StartSet:
    """Generates starts without touching the cache: ``range(count)`` or ``indices``.

    Args:
        cloth: The cloth.
        kind: One of ``"flat"``, ``"crumpled"``, ``"wrapped"``, ``"folded"``, ``"hanging"``.
        count: Number of starts (the first ``count`` of the set).
        seed: Seed of the set; start ``i`` depends only on ``(seed, i)``.
        indices: The starts to generate instead of ``range(count)``.
        config: Generator parameters.
        sim_config: Solver settings.
        batch_size: Starts simulated together (parallel over environments).
        progress: Show a progress bar.
    """
    if kind not in START_KINDS:
        raise ValueError(f"unknown start kind {kind!r}; choose one of {START_KINDS}")
    if indices is None:
        if count is None or int(count) != count or count < 1:
            raise ValueError(f"count must be a positive integer, got {count!r}")
        indices = np.arange(int(count))
    indices = _as_indices(indices)
    config = config or StartConfig()
    sim_config = sim_config or SimConfig()
    positions, held = [], []
    chunks = [indices[s : s + batch_size] for s in range(0, len(indices), batch_size)]
    with progress_bar(progress, f"generating {len(indices)} {kind} starts", len(indices)) as bar:
        for chunk in chunks:
            states = generate_batch(cloth, kind, chunk, seed, config, sim_config)
            positions.append(states.positions)
            held.append(states.held_particles)
            bar(len(chunk))
    identity = start_identity(cloth, kind, seed, config, sim_config)
    return StartSet(np.concatenate(positions), np.concatenate(held), identity, indices)


class StartCache:
    """The cached starts of one identity, generated on demand, start by start.

    Args:
        cloth: The cloth.
        kind: Start kind.
        seed: Seed of the set.
        config: Generator parameters.
        sim_config: Solver settings.
        directory: Cache directory (default :func:`cache_dir`).
        progress: Show a progress bar while generating.
    """

    def __init__(
        self,
        cloth: ClothSpec,
        kind: str,
        seed: int = 0,
        *,
        config: StartConfig | None = None,
        sim_config: SimConfig | None = None,
        directory: Path | str | None = None,
        progress: bool = True,
    ) -> None:
        if kind not in START_KINDS:
            raise ValueError(f"unknown start kind {kind!r}; choose one of {START_KINDS}")
        self.cloth, self.kind, self.seed = cloth, kind, int(seed)
        self.config = config or StartConfig()
        self.sim_config = sim_config or SimConfig()
        self.progress = progress
        self.identity = start_identity(cloth, kind, seed, self.config, self.sim_config)
        key = hashlib.sha1(json.dumps(self.identity, sort_keys=True).encode()).hexdigest()[:16]
        folder = Path(directory) if directory is not None else cache_dir()
        self.path = folder / f"starts-{kind}-{key}.npz"
        rest = build_mesh(cloth).rest_positions
        self._num_particles = len(rest)
        radius = float(np.max(np.linalg.norm(rest - rest.mean(axis=0), axis=1)))
        self._reach = _REACH_MARGIN + self.config.max_offset + 2.0 * radius
        self._memory: dict[int, tuple[np.ndarray, int]] = {}

    def get(self, indices) -> StartSet:
        """The starts ``indices`` (generated and cached where missing), in that order."""
        indices = _as_indices(indices)
        missing = [int(i) for i in dict.fromkeys(indices.tolist()) if int(i) not in self._memory]
        if missing:
            self._memory.update(self._read(self.path))
            missing = [i for i in missing if i not in self._memory]
        if missing and (SHIPPED_STARTS / self.path.name).is_file():
            shipped = self._read(SHIPPED_STARTS / self.path.name)
            self._memory.update({i: shipped[i] for i in missing if i in shipped})
            missing = [i for i in missing if i not in self._memory]
        if missing:
            fresh = generate_starts(
                self.cloth,
                self.kind,
                seed=self.seed,
                indices=np.array(missing),
                config=self.config,
                sim_config=self.sim_config,
                progress=self.progress,
            )
            for i, x, held in zip(missing, fresh.positions, fresh.held_particles, strict=True):
                self._memory[i] = (x, int(held))
            self._write()
        positions = np.stack([self._memory[int(i)][0] for i in indices])
        held = np.array([self._memory[int(i)][1] for i in indices], dtype=np.int64)
        return StartSet(positions, held, self.identity, indices)

    # ------------------------------------------------------------------ files
    def _read(self, path: Path) -> dict[int, tuple[np.ndarray, int]]:
        """The starts in a cache file; ``{}`` (with a warning) if it cannot be trusted."""
        if not path.is_file():
            return {}
        try:
            with np.load(path, allow_pickle=False) as data:
                stored = json.loads(str(data["identity"]))
                indices = np.array(data["indices"])
                positions = np.array(data["positions"])
                held = np.array(data["held_particles"])
                digest = str(data["sha256"])
            problem = self._check(path, stored, indices, positions, held, digest)
        except Exception as error:  # a damaged file raises many types; all mean "regenerate"
            problem = f"unreadable ({type(error).__name__}: {error})"
        if problem is not None:
            warnings.warn(
                f"start cache {path} is {problem}; regenerating the starts",
                RuntimeWarning,
                stacklevel=3,
            )
            return {}
        return {int(i): (x, int(h)) for i, x, h in zip(indices, positions, held, strict=True)}

    def _check(self, path, stored, indices, positions, held, digest) -> str | None:
        """What is wrong with the file's contents, or ``None``."""
        if stored != json.loads(json.dumps(self.identity)):
            return "for another start set"
        count = len(indices)
        if (
            indices.ndim != 1
            or positions.shape != (count, self._num_particles, 3)
            or held.shape != (count,)
            or len(np.unique(indices)) != count
        ):
            return f"of the wrong shape (positions {positions.shape}, indices {indices.shape})"
        if _digest(indices, positions, held) != digest:
            return "corrupt (checksum mismatch)"
        sidecar = path.with_suffix(".json")
        try:
            side = json.loads(sidecar.read_text())
        except (OSError, ValueError) as error:
            return f"missing a readable sidecar {sidecar.name} ({error})"
        if side.get("sha256") != digest or side.get("identity") != stored:
            return f"inconsistent with its sidecar {sidecar.name}"
        if not np.all(np.isfinite(positions)):
            return "holding NaN or infinite positions"
        if positions[..., 2].min() < -_BELOW_TABLE:
            return "holding positions below the table"
        if np.abs(positions[..., :2]).max() > self._reach:
            return f"holding positions more than {self._reach:.2f} m from the table centre"
        return None

    def _write(self) -> None:
        indices = np.array(sorted(self._memory), dtype=np.int64)
        positions = np.stack([self._memory[int(i)][0] for i in indices])
        held = np.array([self._memory[int(i)][1] for i in indices], dtype=np.int64)
        digest = _digest(indices, positions, held)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        temporary = self.path.with_name(f".{self.path.stem}.{os.getpid()}.tmp.npz")
        np.savez_compressed(
            temporary,
            indices=indices,
            positions=positions,
            held_particles=held,
            identity=json.dumps(self.identity, sort_keys=True),
            sha256=digest,
        )
        sidecar = {"identity": self.identity, "indices": indices.tolist(), "sha256": digest}
        side_tmp = self.path.with_name(f".{self.path.stem}.{os.getpid()}.tmp.json")
        side_tmp.write_text(json.dumps(sidecar, indent=2, sort_keys=True))
        os.replace(side_tmp, self.path.with_suffix(".json"))
        os.replace(temporary, self.path)


def load_starts(
    cloth: ClothSpec,
    kind: str,
    count: int | None = None,
    seed: int = 0,
    *,
    indices=None,
    config: StartConfig | None = None,
    sim_config: SimConfig | None = None,
    directory: Path | str | None = None,
    progress: bool = True,
) -> StartSet:
    """Starts ``range(count)`` (or ``indices``) from the cache, generating any that are missing."""
    if indices is None:
        if count is None or int(count) != count or count < 1:
            raise ValueError(f"count must be a positive integer, got {count!r}")
        indices = np.arange(int(count))
    cache = StartCache(
        cloth,
        kind,
        seed,
        config=config,
        sim_config=sim_config,
        directory=directory,
        progress=progress,
    )
    return cache.get(indices)


def _digest(indices: np.ndarray, positions: np.ndarray, held: np.ndarray) -> str:
    sha = hashlib.sha256()
    for array in (indices.astype(np.int64), positions.astype(np.float64), held.astype(np.int64)):
        sha.update(np.ascontiguousarray(array).tobytes())
    return sha.hexdigest()
