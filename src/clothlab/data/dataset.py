"""An on-disk dataset of episodes of any clothlab task (format 2).

Layout of a dataset directory::

    meta.json                  format version and every setting that changes the data
    episode_000000.npz         one file per finished episode, numbered in order of completion
    episode_000001.npz
    ...

Each episode file holds, for its T steps (arrays only, loadable without pickle; key names
follow LeRobot's ``observation.*`` / ``action`` convention):

=======================  ==================  ===============================================
key                      shape               meaning
=======================  ==================  ===============================================
observation.<name>       (T, ...)            each observation entry the action was chosen
                                             from (``observation`` for array observations)
action                   (T, A) float32      the action executed (clipped to [-1, 1])
label                    (T, A) float32      a labeler's action for the same state (DAgger),
                                             only when recorded with a labeler
reward                   (T,) float32        the step's reward
info.<name>              (T,)                each scalar info entry after the step
                                             (``info.coverage``, ``info.reward/<term>``, ...)
feature.<name>           (T, ...)            features derived from the observation at
                                             record time (``feature.fabric``: seed 002's)
frames.<name>            (N, ...) float32    per-frame recordings (``frames.gripper``: the
                                             gripper's position [m]) of all steps
frame_offsets            (T + 1,) int64      step t's frames are ``[offsets[t]:offsets[t+1]]``
episode                  () str              JSON: seed and the recorder's episode metadata
=======================  ==================  ===============================================

Writes are atomic: an episode is written to a temporary file and renamed when complete, so
readers never see a partial file. A recording that is killed loses only the episodes in
progress (at most one per simulated environment, ``--num-envs``); ``clothlab record
--resume`` then records exactly the seeds that are missing. Files get the permissions of any
other file the user creates (the umask), so a dataset shared with a group is readable by it.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

FORMAT_VERSION = 2


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _atomic_write(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600 files
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _differences(stored: dict, wanted: dict, prefix: str = "") -> list[str]:
    """Keys (dotted paths) whose values differ between two JSON-like dicts."""
    keys = sorted(set(stored) | set(wanted))
    out = []
    for key in keys:
        a, b = stored.get(key), wanted.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += _differences(a, b, f"{prefix}{key}.")
        elif a != b:
            out.append(f"{prefix}{key} ({a!r} -> {b!r})")
    return out


class DatasetWriter:
    """Appends episodes to a dataset directory (created if needed).

    Args:
        root: The dataset directory.
        meta: Every setting that changes the recorded data (task, environment config,
            policy, labeler, weights); stored in ``meta.json``.
        resume: Continue a dataset recorded with the same ``meta``; without it, a directory
            that already holds episodes is refused (re-running a recording would duplicate
            its seeds).

    Raises:
        ValueError: If ``root`` holds a dataset with other settings (naming them), or holds
            episodes and ``resume`` is off.
    """

    def __init__(self, root: Path | str, meta: dict, *, resume: bool = False) -> None:
        self.root = Path(root)
        meta = json.loads(json.dumps({"format_version": FORMAT_VERSION, **meta}))
        meta_path = self.root / "meta.json"
        if meta_path.is_file():
            existing = json.loads(meta_path.read_text())
            changed = _differences(existing, meta)
            if changed:
                raise ValueError(
                    f"{self.root} already holds a dataset recorded with other settings: "
                    f"{'; '.join(changed[:6])}; record into a new directory"
                )
            count = len(list(self.root.glob("episode_*.npz")))
            if count and not resume:
                raise ValueError(
                    f"{self.root} already holds {count} episodes; pass --resume to record the "
                    "missing seeds, or choose a new directory"
                )
        else:
            self.root.mkdir(parents=True, exist_ok=True)
            text = json.dumps(meta, indent=2).encode()
            _atomic_write(meta_path, lambda handle: handle.write(text))
        self.meta = meta
        self._next = 1 + max(
            (int(p.stem.split("_")[1]) for p in self.root.glob("episode_*.npz")), default=-1
        )

    def recorded_seeds(self) -> set[int]:
        """Seeds of the episodes already in the dataset."""
        dataset = Dataset(self.root)
        return {int(dataset.episode_meta(i)["seed"]) for i in range(len(dataset))}

    def write_episode(self, arrays: dict[str, np.ndarray], episode: dict) -> Path:
        """Writes one finished episode.

        Args:
            arrays: The episode's arrays by key (see the module docstring), each with a
                leading step dimension T (``frames.*`` and ``frame_offsets`` excepted).
            episode: Episode metadata (JSON-serializable), with at least ``seed``.

        Returns:
            The episode file.
        """
        if "seed" not in episode:
            raise ValueError("episode metadata must hold the episode's seed")
        if "action" not in arrays or len(arrays["action"]) == 0:
            raise ValueError("an episode needs at least one step with an action")
        content = {k: np.asarray(v) for k, v in arrays.items()}
        content["episode"] = np.array(json.dumps(episode))
        path = self.root / f"episode_{self._next:06d}.npz"
        _atomic_write(path, lambda handle: np.savez_compressed(handle, **content))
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
        try:
            self.meta = json.loads(meta_path.read_text())
        except ValueError as error:
            raise ValueError(f"{meta_path} is not valid JSON ({error})") from error
        if self.meta.get("format_version") != FORMAT_VERSION:
            raise ValueError(
                f"{self.root} has dataset format {self.meta.get('format_version')}, this "
                f"clothlab reads format {FORMAT_VERSION}; record it again with `clothlab record`"
            )
        self.files = sorted(
            self.root.glob("episode_*.npz"), key=lambda p: int(p.stem.split("_")[1])
        )

    def __len__(self) -> int:
        return len(self.files)

    def episode(self, index: int) -> dict:
        """All arrays of episode ``index`` and its metadata under ``"episode"`` (a dict)."""
        path = self.files[index]
        try:
            with np.load(path, allow_pickle=False) as data:
                episode = {key: np.array(data[key]) for key in data.files}
            episode["episode"] = json.loads(str(episode["episode"]))
            if "action" not in episode:
                raise KeyError("action")
        except Exception as error:
            raise ValueError(f"{path} is not a valid episode file ({error})") from error
        return episode

    def episode_meta(self, index: int) -> dict:
        """The metadata of episode ``index`` (reads only that entry)."""
        path = self.files[index]
        try:
            with np.load(path, allow_pickle=False) as data:
                return json.loads(str(data["episode"]))
        except Exception as error:
            raise ValueError(f"{path} is not a valid episode file ({error})") from error

    def steps(self, keys: tuple[str, ...] = ("action",)) -> dict[str, np.ndarray]:
        """The given per-step arrays of all episodes, concatenated along the first axis."""
        if not self.files:
            raise ValueError(f"{self.root} holds no episodes")
        parts: dict[str, list[np.ndarray]] = {k: [] for k in keys}
        for i in range(len(self)):
            episode = self.episode(i)
            for key in keys:
                if key not in episode:
                    raise KeyError(f"{self.files[i]} has no {key!r}; it holds {sorted(episode)}")
                parts[key].append(episode[key])
        return {k: np.concatenate(v) for k, v in parts.items()}
