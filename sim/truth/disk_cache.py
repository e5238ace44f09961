"""The on-disk cache of deterministic products: `$XNAV_CACHE_DIR` (default `~/.cache/xnav`).

Each product lives in its own sub-directory under a key that hashes everything it depends on
(`digest`), so a changed input, constant or library version reads as a miss, never as a stale
hit; files are written to a temporary name and moved into place, so concurrent runs never read
half a file. Users of it: the PINT phase tables (`sim.truth.pint_phase`, "truth_phase") and the
ground's finite templates and their phase offsets (`sim.ground.templates`, "ground_templates").
"""

from __future__ import annotations

import hashlib
import logging
import os
from pathlib import Path

# what a cache miss is building, for the commands that show progress (`sim.loop.progress`):
# the first run over new dates spends 20-40 s in PINT with nothing else to show
BUILD_LOG = logging.getLogger("xnav.build")


def cache_root() -> Path:
    root = os.environ.get("XNAV_CACHE_DIR")
    return Path(root) if root else Path.home() / ".cache" / "xnav"


def announce_build(what: str, where: Path) -> None:
    """Say on the build log what a cache miss is computing now and where it will be kept."""
    BUILD_LOG.info("%s (once: cached in %s)", what, where)


def digest(*parts, length: int = 24) -> str:
    """sha256 of the parts' reprs (floats by repr: exact), hex, `length` characters."""
    h = hashlib.sha256()
    for part in parts:
        h.update(part if isinstance(part, bytes) else repr(part).encode())
        h.update(b"\0")
    return h.hexdigest()[:length]


def source_digest(*modules) -> str:
    """A digest of the modules' source files: the code that computes a cached product."""
    return digest(*(Path(m.__file__).read_bytes() for m in modules))


def write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.tmp{os.getpid()}")
    tmp.write_bytes(data)
    os.replace(tmp, path)
