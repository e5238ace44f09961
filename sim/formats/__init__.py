"""Standard file formats in and out: OGIP event files, spacecraft orbit files, Tempo2 .tim,
CCSDS OEM, pulse templates; and the ground-side TOA pipeline on real event data.

Each module is one format (or one step). What a module cannot interpret is refused with a
`FormatError` (a ValueError) naming the file, extension and keyword or column.
"""

from __future__ import annotations

from ephemeris.errors import InputError


class FormatError(InputError):
    """A file this package cannot interpret: says which file, where and which keyword/column."""
