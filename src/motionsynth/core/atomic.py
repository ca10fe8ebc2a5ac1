"""Atomic writes: a file or folder appears complete or not at all (temporary name, flush, rename)."""

from __future__ import annotations

import contextlib
import errno
import io
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from motionsynth.core.errors import MotionsynthError, StorageError

# errors that mean "the disk cannot take this file", worth one clear sentence
STORAGE_ERRNOS = {errno.ENOSPC, errno.EFBIG, errno.EROFS, getattr(errno, "EDQUOT", errno.ENOSPC)}


def storage_error(path: Path, error: OSError) -> StorageError | None:
    """A one-sentence :class:`StorageError` for a write to ``path`` that failed for lack of
    space (or a size limit, or a read-only disk); None for any other OSError."""
    if error.errno not in STORAGE_ERRNOS:
        return None
    try:
        free = f"; {shutil.disk_usage(Path(path).parent).free / 1e6:.1f} MB free on that disk"
    except OSError:
        free = ""
    return StorageError(f"could not write {path}: {error.strerror or error}{free}")


@contextlib.contextmanager
def _storage_errors(path: Path) -> Iterator[None]:
    try:
        yield
    except OSError as error:
        converted = storage_error(path, error)
        if converted is None:
            raise
        raise converted from error


def check_parent(path: Path) -> None:
    """Fail with one sentence unless ``path``'s folder exists and is writable."""
    parent = path.parent
    if not parent.is_dir():
        raise MotionsynthError(f"cannot write {path}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise MotionsynthError(f"cannot write {path}: folder {parent} is not writable")


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder, then rename."""
    path = Path(path)
    check_parent(path)
    with _storage_errors(path):
        handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with _storage_errors(path), os.fdopen(handle, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise


def write_arrays_atomic(path: Path, **arrays) -> None:
    """Numpy arrays as an ``.npz`` at ``path``, written atomically (read back with ``np.load``)."""
    import numpy as np

    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    write_bytes_atomic(path, buffer.getvalue())


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary sibling path to write to; it is renamed onto ``path`` on success."""
    path = Path(path)
    check_parent(path)
    temporary = path.parent / f".{path.name}.{os.getpid()}.tmp{path.suffix}"
    try:
        with _storage_errors(path):
            yield temporary
        os.replace(temporary, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)


@contextlib.contextmanager
def atomic_directory(path: Path, *, overwrite: bool = False) -> Iterator[Path]:
    """Yield a temporary sibling folder; on success it replaces ``path``, on failure it is removed."""
    path = Path(path)
    check_parent(path)
    if path.exists() and not overwrite:
        raise MotionsynthError(f"{path} already exists; choose another output or remove it")
    with _storage_errors(path):
        temporary = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"))
    try:
        with _storage_errors(path):
            yield temporary
        if path.exists():
            shutil.rmtree(path)
        os.replace(temporary, path)
    finally:
        shutil.rmtree(temporary, ignore_errors=True)
