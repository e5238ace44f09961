"""Reading the project's text data files (.par timing models, profile templates): UTF-8 only,
and a missing, non-regular or undecodable file is the reader's own error, not an OSError
traceback (nor a hang on a FIFO)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path


def read_utf8_text(path: Path, refuse: Callable[[str], Exception]) -> str:
    """The text of `path`; a missing, non-regular (directory, FIFO, device) or non-UTF-8 file
    raises `refuse(reason)` instead."""
    path = Path(path)
    if path.exists() and not path.is_file():
        raise refuse("not a regular file (a directory, FIFO or device)")
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise refuse("file not found") from None
    except UnicodeDecodeError as exc:
        raise refuse(f"not UTF-8 text ({exc.reason})") from None
