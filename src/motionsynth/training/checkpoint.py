"""Checkpoints: atomic to write, and loading never runs code from the file.

A checkpoint is a ``torch.save`` of plain containers, tensors and numbers, read back with
``torch.load(weights_only=True)``, which refuses any pickled object other than those.
"""

from __future__ import annotations

import io
import pickle
import zipfile
from pathlib import Path

import torch

from motionsynth.core.atomic import write_bytes_atomic
from motionsynth.core.errors import MotionsynthError

FORMAT = "motionsynth-checkpoint"
VERSION = 1


def save_checkpoint(payload: dict, path: str | Path) -> None:
    """Write atomically (temporary file, flush, fsync, rename) through core.atomic."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    torch.save({"format": FORMAT, "version": VERSION, **payload}, buffer)
    write_bytes_atomic(path, buffer.getvalue())


def load_checkpoint(path: str | Path) -> dict:
    """Read a checkpoint on the CPU; anything but a motionsynth checkpoint is refused."""
    path = Path(path)
    if not path.is_file():
        raise MotionsynthError(f"checkpoint {path} does not exist")
    if not zipfile.is_zipfile(path):  # torch.save writes a zip archive; anything else is damaged or foreign
        raise MotionsynthError(f"{path}: not a readable checkpoint (corrupted or truncated: not a torch.save archive)")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as error:
        raise MotionsynthError(
            f"{path}: refusing to load: the file holds pickled objects that are not plain data ({str(error).splitlines()[0]})"
        ) from None
    except (RuntimeError, EOFError, OSError, ValueError) as error:
        raise MotionsynthError(
            f"{path}: not a readable checkpoint (corrupted or truncated: {str(error).splitlines()[0]})"
        ) from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise MotionsynthError(f"{path}: not a motionsynth checkpoint")
    if payload.get("version") != VERSION:
        raise MotionsynthError(
            f"{path}: checkpoint version {payload.get('version')} is not supported (expected {VERSION})"
        )
    return payload


def checkpoints(run_dir: str | Path) -> list[Path]:
    """The run's checkpoints, oldest first."""
    folder = Path(run_dir) / "checkpoints"
    return sorted(folder.glob("checkpoint-*.pt"), key=lambda p: int(p.stem.split("-")[1])) if folder.is_dir() else []


def latest_checkpoint(run_dir: str | Path) -> Path:
    found = checkpoints(run_dir)
    if not found:
        raise MotionsynthError(
            f"{run_dir} holds no checkpoint (expected {Path(run_dir) / 'checkpoints' / 'checkpoint-<step>.pt'})"
        )
    return found[-1]
