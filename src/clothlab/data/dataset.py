"""An on-disk dataset of flattening episodes.

Layout of a dataset directory::

    meta.json                  format version, what was recorded and how (written first)
    episode_000000.npz         one file per finished episode
    episode_000001.npz
    ...

Each episode file holds, for its T steps (arrays only, loadable without pickle):

===================  ======================  ===============================================
key                  shape, dtype            meaning
===================  ======================  ===============================================
rgb                  (T, H, W, 3) uint8      the observation each action was chosen from
depth                (T, H, W) float16       its depth image [m]
features             (T, F) float32          fabric features (``clothlab.perception``)
pick                 (T, 2) float32          pick label, normalized pixels in [-1, 1]
place                (T, 2) float32          place label, normalized pixels in [-1, 1]
coverage_before      (T,) float32            coverage before the step
coverage_after       (T,) float32            coverage after it
grasped              (T,) int32              particles grasped (0: the pick missed)
path                 (N, 3) float32          gripper positions of every frame [m], all steps
path_offsets         (T + 1,) int64          step t's frames are ``path[offsets[t]:offsets[t+1]]``
info                 () str                  JSON: seed, policy, cloth and other metadata
===================  ======================  ===============================================

Writes are atomic: an episode is written to a temporary file and renamed when complete, so
a recording that is killed loses at most the episode in progress, and readers never see a
partial file.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

FORMAT_VERSION = 1
_EPISODE_KEYS = (
    "rgb",
    "depth",
    "features",
    "pick",
    "place",
    "coverage_before",
    "coverage_after",
    "grasped",
    "path",
    "path_offsets",
    "info",
)


def _atomic_write(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class DatasetWriter:
    """Appends episodes to a dataset directory (created if needed).

    Args:
        root: The dataset directory.
        meta: What is being recorded (cloth, policy, settings); stored in ``meta.json``.
            Appending to an existing dataset requires the same ``meta``.
    """

    def __init__(self, root: Path | str, meta: dict) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        meta = {"format_version": FORMAT_VERSION, **meta}
        meta_path = self.root / "meta.json"
        if meta_path.is_file():
            existing = json.loads(meta_path.read_text())
            if existing != json.loads(json.dumps(meta)):
                raise ValueError(
                    f"{self.root} already holds a dataset recorded with other settings; "
                    "use a new directory"
                )
        else:
            text = json.dumps(meta, indent=2).encode()
            _atomic_write(meta_path, lambda handle: handle.write(text))
        self._next = len(sorted(self.root.glob("episode_*.npz")))

    def write_episode(self, steps: list[dict], info: dict) -> Path:
        """Writes one finished episode.

        Args:
            steps: Per step: ``rgb``, ``depth``, ``features``, ``pick``, ``place``,
                ``coverage_before``, ``coverage_after``, ``grasped`` and ``path``
                (gripper positions of the step's frames, shape (F, 3)).
            info: Episode metadata (JSON-serializable).

        Returns:
            The episode file.
        """
        if not steps:
            raise ValueError("an episode needs at least one step")
        lengths = [len(s["path"]) for s in steps]
        arrays = {
            "rgb": np.stack([s["rgb"] for s in steps]).astype(np.uint8),
            "depth": np.stack([s["depth"] for s in steps]).astype(np.float16),
            "features": np.stack([s["features"] for s in steps]).astype(np.float32),
            "pick": np.stack([s["pick"] for s in steps]).astype(np.float32),
            "place": np.stack([s["place"] for s in steps]).astype(np.float32),
            "coverage_before": np.array([s["coverage_before"] for s in steps], np.float32),
            "coverage_after": np.array([s["coverage_after"] for s in steps], np.float32),
            "grasped": np.array([s["grasped"] for s in steps], np.int32),
            "path": np.concatenate([np.reshape(s["path"], (-1, 3)) for s in steps]).astype(
                np.float32
            ),
            "path_offsets": np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
            "info": np.array(json.dumps(info)),
        }
        path = self.root / f"episode_{self._next:06d}.npz"
        _atomic_write(path, lambda handle: np.savez_compressed(handle, **arrays))
        self._next += 1
        return path


class Dataset:
    """Reads a dataset directory written by :class:`DatasetWriter`.

    Args:
        root: The dataset directory.
    """

    def __init__(self, root: Path | str) -> None:
        self.root = Path(root)
        meta_path = self.root / "meta.json"
        if not meta_path.is_file():
            raise FileNotFoundError(
                f"{self.root} is not a clothlab dataset (no meta.json); record one with "
                "`clothlab record`"
            )
        self.meta = json.loads(meta_path.read_text())
        if self.meta.get("format_version") != FORMAT_VERSION:
            raise ValueError(
                f"{self.root} has dataset format {self.meta.get('format_version')}, this "
                f"clothlab reads format {FORMAT_VERSION}"
            )
        self.files = sorted(self.root.glob("episode_*.npz"))

    def __len__(self) -> int:
        return len(self.files)

    def episode(self, index: int) -> dict[str, np.ndarray]:
        """All arrays of episode ``index`` (``info`` decoded to a dict)."""
        path = self.files[index]
        try:
            with np.load(path, allow_pickle=False) as data:
                episode = {key: data[key] for key in _EPISODE_KEYS}
        except Exception as error:
            raise ValueError(f"{path} is not a valid episode file ({error})") from error
        episode["info"] = json.loads(str(episode["info"]))
        return episode

    def steps(self, keys: tuple[str, ...] = ("features", "pick", "place")) -> dict:
        """The given per-step arrays of all episodes, concatenated along the first axis."""
        parts: dict[str, list[np.ndarray]] = {k: [] for k in keys}
        for i in range(len(self)):
            episode = self.episode(i)
            for key in keys:
                parts[key].append(episode[key])
        if not self.files:
            raise ValueError(f"{self.root} holds no episodes")
        return {k: np.concatenate(v) for k, v in parts.items()}
