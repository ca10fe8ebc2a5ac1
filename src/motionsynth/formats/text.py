"""Reading a text motion file: one clear error for an unreadable or non-UTF-8 file."""

from __future__ import annotations

from pathlib import Path

from motionsynth.core.errors import MotionFormatError


def read_text(path: Path, encoding: str = "utf-8") -> str:
    """The file's text; a file that cannot be read or is not UTF-8 is a :class:`MotionFormatError`."""
    try:
        return Path(path).read_bytes().decode(encoding)
    except OSError as error:
        raise MotionFormatError(path, f"cannot read file ({error.strerror or error})") from None
    except UnicodeDecodeError as error:
        raise MotionFormatError(path, f"not a text file (byte {error.start} is not UTF-8)") from None
