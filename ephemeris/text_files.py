"""Reading the project's text data files (.par timing models, profile templates): UTF-8 only,
at most `MAX_TEXT_BYTES`, and a missing, non-regular, oversized or undecodable file is the
reader's own error, not an OSError traceback (nor a hang on a FIFO, nor memory filled)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

MAX_TEXT_BYTES = 16 * 1024**2      # the largest real .par files (DMX, waves) are ~100 kB


def read_utf8_text(path: Path, refuse: Callable[[str], Exception],
                   max_bytes: int = MAX_TEXT_BYTES) -> str:
    """The text of `path`; a missing, non-regular (directory, FIFO, device), larger than
    `max_bytes` or non-UTF-8 file raises `refuse(reason)` instead."""
    path = Path(path)
    if path.exists() and not path.is_file():
        raise refuse("not a regular file (a directory, FIFO or device)")
    if path.is_file() and path.stat().st_size > max_bytes:
        raise refuse(f"{path.stat().st_size} bytes, above the limit {max_bytes} bytes")
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise refuse("file not found") from None
    except UnicodeDecodeError as exc:
        raise refuse(f"not UTF-8 text ({exc.reason})") from None
