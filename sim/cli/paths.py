"""Output paths against input paths, checked before any work by every `xnav` command that writes.

An output may not be an input, hold one (an output folder around the scenario or the event file)
or sit inside one: `xnav toa --events ev.evt --tim ev.evt` would otherwise replace the event file
with a .tim and exit 0. Paths are compared after resolving symbolic links and `..`, and an
existing file is also compared by (device, inode), so a hard link or a second spelling of the
same file is caught. A default output folder (`out/<scenario name>`) must stay inside `out/`
whatever the scenario's name says.
"""

from __future__ import annotations

import os
from pathlib import Path

from ephemeris.errors import InputError
from sim.scenario.checks import plain_name

DEFAULT_OUT_ROOT = Path("out")


class OutputPathError(InputError):
    """An output path that would overwrite, hold or sit inside an input, or leave its folder."""


def _same_file(a: Path, b: Path) -> bool:
    try:
        sa, sb = os.stat(a), os.stat(b)
    except OSError:
        return False
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def _clash(out: Path, inp: Path) -> str | None:
    """Why output `out` may not be written next to input `inp` (None: no clash)."""
    o, i = out.resolve(), inp.resolve()
    if o == i or _same_file(out, inp):
        return "is the same file as"
    if i.is_relative_to(o):
        return "contains"
    if o.is_relative_to(i):
        return "is inside"
    return None


def check_outputs_apart(outputs: dict[str, str], inputs: dict[str, str]) -> None:
    """Refuse any output (flag -> path) that equals, contains or sits inside an input (flag ->
    path); the error names both flags and both paths."""
    for out_flag, out_text in outputs.items():
        for in_flag, in_text in inputs.items():
            why = _clash(Path(out_text), Path(in_text))
            if why:
                raise OutputPathError(f"{out_flag} {out_text} {why} the input {in_flag} "
                                      f"{in_text}: an output may not overwrite or hold an input")


def default_out_dir(name: str, suffix: str = "") -> Path:
    """`out/<name><suffix>`, refused when the name would put it anywhere but directly in `out/`
    (a scenario name `../../elsewhere/x` or `/abs/path`)."""
    path = DEFAULT_OUT_ROOT / f"{name}{suffix}"
    why = plain_name(name)
    if why is None and path.resolve().parent != DEFAULT_OUT_ROOT.resolve():
        why = f"the output folder would leave {DEFAULT_OUT_ROOT}/"
    if why:
        raise OutputPathError(f"scenario.name {name!r}: {why} (or give --out DIR)")
    return path
