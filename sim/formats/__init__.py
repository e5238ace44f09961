"""Standard file formats in and out: OGIP event files, spacecraft orbit files, Tempo2 .tim,
CCSDS OEM, pulse templates. File formats only: what is done with the data (the real-data TOA
pipeline, an OEM flown as the truth) lives in `sim.ground` and `sim.truth`.

Each module is one format (or one step). What a module cannot interpret is refused with a
`FormatError` (a ValueError) naming the file, extension and keyword or column.
"""

from __future__ import annotations

from ephemeris.errors import InputError


class FormatError(InputError):
    """A file this package cannot interpret: says which file, where and which keyword/column."""
