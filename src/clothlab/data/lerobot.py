"""``clothlab export lerobot``: a clothlab dataset in LeRobot's dataset layout (v3.0).

LeRobot (``lerobot`` 0.4, codebase version ``v3.0``) keeps a dataset as::

    meta/info.json                                  features, fps, counts, path templates
    meta/stats.json                                 min / max / mean / std / count per feature
    meta/tasks.parquet                              task strings (the index) -> task_index
    meta/episodes/chunk-000/file-000.parquet        one row per episode: length, frame range,
                                                    data file, per-episode stats
    data/chunk-000/file-000.parquet                 one row per frame

Frames carry ``observation.images.rgb`` (PNG bytes in parquet, LeRobot's ``image`` dtype; no
video encoder needed), ``observation.depth`` [m] where recorded, ``observation.state`` (the
particle positions [m], flattened, where recorded), ``observation.environment_state`` (the
fabric feature), ``action``, ``next.reward``, ``next.done``, and LeRobot's bookkeeping columns
(``timestamp``, ``frame_index``, ``episode_index``, ``index``, ``task_index``). Needs pyarrow
(``pip install -e '.[export]'``); the ``lerobot`` package itself is not needed to export.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro

from clothlab.checks import CommandConfig, require_flag
from clothlab.data.dataset import Dataset

CODEBASE_VERSION = "v3.0"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
#: LeRobot's default quantiles, reported in the stats like LeRobot's own writer does.
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)


@dataclass
class ExportLeRobot(CommandConfig):
    """Export a clothlab dataset (``clothlab record``) in LeRobot's dataset layout (v3.0)."""

    dataset: tyro.conf.Positional[Path]
    """The clothlab dataset directory."""
    out: tyro.conf.Positional[Path]
    """The LeRobot dataset directory to write (must not exist, unless --overwrite)."""
    task: str = "flatten the cloth"
    """The natural-language task of every episode."""
    fps: int = 1
    """Frames per second (one frame per decision; pick-and-place steps are not periodic)."""
    overwrite: bool = False
    """Replace --out if it exists."""

    def validate(self) -> None:
        require_flag("fps", self.fps >= 1, "must be >= 1", self.fps)
        if not (Path(self.dataset) / "meta.json").is_file():
            raise FileNotFoundError(f"--dataset {self.dataset} is not a clothlab dataset")
        require_flag(
            "out",
            self.overwrite or not Path(self.out).exists(),
            "exists; choose a new directory or pass --overwrite",
            str(self.out),
        )


def _png(image: np.ndarray) -> bytes:
    import imageio.v3 as iio

    return iio.imwrite("<bytes>", np.asarray(image, dtype=np.uint8), extension=".png")


def _frame_columns(episode: dict) -> dict[str, np.ndarray]:
    """The per-frame arrays of one clothlab episode under LeRobot's names."""
    columns = {"action": episode["action"].astype(np.float32)}
    if "observation.rgb" in episode:
        columns["observation.images.rgb"] = episode["observation.rgb"]
    if "observation.depth" in episode:
        columns["observation.depth"] = episode["observation.depth"].astype(np.float32)
    if "observation.state" in episode:
        state = episode["observation.state"]
        columns["observation.state"] = state.reshape(len(state), -1).astype(np.float32)
    if "observation" in episode:
        columns["observation.state"] = episode["observation"].reshape(len(episode["action"]), -1)
    if "feature.fabric" in episode:
        columns["observation.environment_state"] = episode["feature.fabric"].astype(np.float32)
    columns["next.reward"] = episode["reward"].astype(np.float32)
    done = np.zeros(len(episode["action"]), bool)
    done[-1] = True
    columns["next.done"] = done
    return columns


def _feature(name: str, values: np.ndarray) -> dict:
    if name == "observation.images.rgb":
        return {
            "dtype": "image",
            "shape": list(values.shape[1:]),
            "names": ["height", "width", "channels"],
        }
    shape = list(values.shape[1:]) or [1]
    dtype = "bool" if values.dtype == bool else str(values.dtype)
    return {"dtype": dtype, "shape": shape, "names": None}


def _stats(name: str, values: np.ndarray) -> dict:
    """LeRobot's statistics of a feature: images per channel in [0, 1], shape (3, 1, 1)."""
    if name == "observation.images.rgb":
        data = values.astype(np.float64).transpose(0, 3, 1, 2) / 255.0  # (T, C, H, W)
        axes, keep = (0, 2, 3), True
    else:
        data = (
            values.astype(np.float64).reshape(len(values), -1)
            if values.ndim > 1
            else (values.astype(np.float64)[:, None])
        )
        axes, keep = 0, False
    out = {
        "min": data.min(axis=axes, keepdims=keep),
        "max": data.max(axis=axes, keepdims=keep),
        "mean": data.mean(axis=axes, keepdims=keep),
        "std": data.std(axis=axes, keepdims=keep),
        "count": np.array([len(values)]),
    }
    for q in QUANTILES:
        out[f"q{int(q * 100):02d}"] = np.quantile(data, q, axis=axes, keepdims=keep)
    if name == "observation.images.rgb":  # (1, C, 1, 1) -> (C, 1, 1), as LeRobot keeps them
        out = {k: (v if k == "count" else v[0]) for k, v in out.items()}
    elif values.ndim > 2:
        shape = values.shape[1:]
        out = {k: (v if k == "count" else v.reshape(shape)) for k, v in out.items()}
    return out


def _aggregate(per_episode: list[dict]) -> dict:
    """Dataset statistics from per-episode ones (weighted mean and pooled variance)."""
    counts = np.array([s["count"][0] for s in per_episode], dtype=np.float64)
    weights = counts / counts.sum()
    means = np.stack([s["mean"] for s in per_episode])
    shape = (-1,) + (1,) * (means.ndim - 1)
    mean = (weights.reshape(shape) * means).sum(axis=0)
    variances = np.stack([s["std"] ** 2 for s in per_episode])
    variance = (weights.reshape(shape) * (variances + (means - mean) ** 2)).sum(axis=0)
    out = {
        "min": np.min(np.stack([s["min"] for s in per_episode]), axis=0),
        "max": np.max(np.stack([s["max"] for s in per_episode]), axis=0),
        "mean": mean,
        "std": np.sqrt(variance),
        "count": np.array([int(counts.sum())]),
    }
    for key in per_episode[0]:
        if key.startswith("q"):  # quantiles do not pool exactly; LeRobot averages them too
            out[key] = (weights.reshape(shape) * np.stack([s[key] for s in per_episode])).sum(0)
    return out


def export_lerobot(args: ExportLeRobot) -> dict:
    """Writes ``args.out``; returns a summary (episodes, frames, features)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as error:
        raise ImportError(
            f"exporting to LeRobot needs pyarrow ({error}); install it with "
            "`pip install -e '.[export]'`"
        ) from error
    source = Dataset(args.dataset)
    if not len(source):
        raise ValueError(f"{args.dataset} holds no episodes to export")
    out = Path(args.out)
    if out.exists():
        shutil.rmtree(out)
    (out / "meta" / "episodes" / "chunk-000").mkdir(parents=True)
    (out / "data" / "chunk-000").mkdir(parents=True)
    frames: dict[str, list] = {}
    episode_rows: list[dict] = []
    per_feature_stats: dict[str, list[dict]] = {}
    features: dict[str, dict] = {}
    index = 0
    for episode_index in range(len(source)):
        columns = _frame_columns(source.episode(episode_index))
        length = len(columns["action"])
        columns.update(
            {
                "timestamp": (np.arange(length) / args.fps).astype(np.float32),
                "frame_index": np.arange(length, dtype=np.int64),
                "episode_index": np.full(length, episode_index, dtype=np.int64),
                "index": np.arange(index, index + length, dtype=np.int64),
                "task_index": np.zeros(length, dtype=np.int64),
            }
        )
        row = {
            "episode_index": episode_index,
            "tasks": [args.task],
            "length": length,
            "data/chunk_index": 0,
            "data/file_index": 0,
            "dataset_from_index": index,
            "dataset_to_index": index + length,
            "meta/episodes/chunk_index": 0,
            "meta/episodes/file_index": 0,
        }
        for name, values in columns.items():
            features.setdefault(name, _feature(name, values))
            stats = _stats(name, values)
            per_feature_stats.setdefault(name, []).append(stats)
            for stat, value in stats.items():
                row[f"stats/{name}/{stat}"] = value.tolist()
            if name == "observation.images.rgb":
                frames.setdefault(name, []).extend({"bytes": _png(v), "path": None} for v in values)
            else:
                frames.setdefault(name, []).extend(
                    v.tolist() if v.ndim else v.item() for v in values
                )
        episode_rows.append(row)
        index += length
    pq.write_table(pa.table(frames), out / DATA_PATH.format(chunk_index=0, file_index=0))
    pq.write_table(
        pa.Table.from_pylist(episode_rows), out / EPISODES_PATH.format(chunk_index=0, file_index=0)
    )
    tasks = pa.table({"task_index": [0], "__index_level_0__": [args.task]})
    tasks = tasks.replace_schema_metadata(
        {b"pandas": json.dumps(_pandas_index_metadata("__index_level_0__", "task")).encode()}
    )
    pq.write_table(tasks, out / "meta" / "tasks.parquet")
    stats = {name: _aggregate(values) for name, values in per_feature_stats.items()}
    (out / "meta" / "stats.json").write_text(
        json.dumps({n: {k: v.tolist() for k, v in s.items()} for n, s in stats.items()}, indent=2)
    )
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": "clothlab",
        "total_episodes": len(episode_rows),
        "total_frames": index,
        "total_tasks": 1,
        "chunks_size": 1000,
        "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 200,
        "fps": args.fps,
        "splits": {"train": f"0:{len(episode_rows)}"},
        "data_path": DATA_PATH,
        "video_path": None,
        "features": features,
        "clothlab": {"source": str(args.dataset), "meta": source.meta},
    }
    (out / "meta" / "info.json").write_text(json.dumps(info, indent=2))
    return {"episodes": len(episode_rows), "frames": index, "features": sorted(features)}


def _pandas_index_metadata(column: str, name: str) -> dict:
    """The parquet metadata pandas writes for a string index, so ``pd.read_parquet`` gives
    LeRobot's tasks table (task strings as the index)."""
    return {
        "index_columns": [column],
        "column_indexes": [],
        "columns": [
            {
                "name": "task_index",
                "field_name": "task_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {
                "name": name,
                "field_name": column,
                "pandas_type": "unicode",
                "numpy_type": "object",
                "metadata": None,
            },
        ],
        "creator": {"library": "clothlab"},
        "pandas_version": "2.0.0",
    }
