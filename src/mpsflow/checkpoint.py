"""Checkpoints: the complete evolving state of a run in one file, written
atomically (temporary file, fsync, rename) and verified by a SHA-256 checksum,
so that a truncated or corrupt file is detected and an older one used.

Particles are stored in the solver's current order; restarting from them
repeats the uninterrupted run bit for bit (same backend and thread count).
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
import zipfile

import numpy as np

from .io.files import atomic_write

ARRAYS = ("pos", "vel", "pressure", "kind", "id")
PATTERN = "checkpoint_*.npz"


class CheckpointError(Exception):
    pass


def _digest(arrays: dict, meta: str) -> str:
    h = hashlib.sha256()
    for name in ARRAYS:
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    h.update(meta.encode())
    return h.hexdigest()


def save(folder: Path, step: int, arrays: dict, meta: dict, keep: int) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    meta_text = json.dumps(meta, sort_keys=True)
    path = folder / f"checkpoint_{step:010d}.npz"
    atomic_write(path, lambda f: np.savez(f, **{k: arrays[k] for k in ARRAYS}, meta=np.array(meta_text),
                                          checksum=np.array(_digest(arrays, meta_text))))
    for old in sorted(folder.glob(PATTERN))[:-keep]:
        old.unlink()
    return path


def load(path: Path) -> tuple[dict, dict]:
    """Arrays and meta of a checkpoint; CheckpointError if it is damaged."""
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in ARRAYS}
            meta_text, checksum = str(z["meta"]), str(z["checksum"])
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        raise CheckpointError(f"{path.name}: unreadable ({e.__class__.__name__}: {e})") from None
    if _digest(arrays, meta_text) != checksum:
        raise CheckpointError(f"{path.name}: checksum mismatch (corrupt)")
    return arrays, json.loads(meta_text)


def newest_valid(folder: Path, warn=print) -> tuple[Path, dict, dict]:
    """The newest checkpoint that loads and verifies; older ones are tried in turn."""
    for path in sorted(folder.glob(PATTERN), reverse=True):
        try:
            arrays, meta = load(path)
            return path, arrays, meta
        except CheckpointError as e:
            warn(f"mpsflow: skipping damaged checkpoint {e}; trying the previous one")
    raise CheckpointError(f"no valid checkpoint in {folder}")
