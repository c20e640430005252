"""Training checkpoints that cannot lie: a content hash, and loading without unpickling code.

A checkpoint file is one header line, ``clothlab-ppo-checkpoint-2 sha256=<hex>``, followed by
a ``torch.save`` payload of plain data (tensors, numbers, strings, lists, dicts). Reading
checks the payload's SHA-256 against the header and loads it with ``weights_only=True``, so a
flipped byte is refused with an error naming the file instead of changing results silently.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from pathlib import Path

import torch

#: First bytes of a checkpoint file, followed by the SHA-256 of the torch payload and a newline.
CHECKPOINT_MAGIC = b"clothlab-ppo-checkpoint-2 sha256="
_STATE_KEYS = ("agent", "optimizer", "norm", "generator", "torch_rng", "steps", "updates")


def write_checkpoint(path: Path | str, state: dict) -> None:
    """Writes ``state`` (tensors, numbers, strings, lists, dicts) with a content hash,
    atomically (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    torch.save(state, buffer)
    payload = buffer.getvalue()
    header = CHECKPOINT_MAGIC + hashlib.sha256(payload).hexdigest().encode() + b"\n"
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(header + payload)
    tmp.replace(path)


def read_checkpoint(path: Path | str) -> dict:
    """The state of a checkpoint written by :func:`write_checkpoint`.

    The payload's SHA-256 must match the header and it is loaded with
    ``torch.load(weights_only=True)`` (no arbitrary code from the file runs).

    Raises:
        FileNotFoundError: If there is no file at ``path``.
        ValueError: Naming the file, if it is not an intact clothlab PPO checkpoint.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(
            f"no PPO checkpoint at {path}; train one with `clothlab train fling`"
        )
    raw = path.read_bytes()
    fix = "re-create it with `clothlab train fling`"
    end = raw.find(b"\n", 0, len(CHECKPOINT_MAGIC) + 80)
    if not raw.startswith(CHECKPOINT_MAGIC) or end < 0:
        raise ValueError(f"{path} is not a clothlab PPO checkpoint (no valid header); {fix}")
    digest, payload = raw[len(CHECKPOINT_MAGIC) : end].decode("ascii", "replace"), raw[end + 1 :]
    if hashlib.sha256(payload).hexdigest() != digest:
        raise ValueError(f"{path} is corrupt (its content does not match its SHA-256); {fix}")
    try:
        state = torch.load(io.BytesIO(payload), weights_only=True)
        missing = [key for key in _STATE_KEYS if key not in state]
        if missing:
            raise KeyError(f"missing {missing}")
        json.loads(state["config"])
    except Exception as error:  # unpickling, key and JSON errors all mean "not valid"
        raise ValueError(f"{path} is not a valid PPO checkpoint ({error}); {fix}") from error
    return state
