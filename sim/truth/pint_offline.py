"""PINT on this project's terms: no network, DE421 from the local kernel, quiet logging.

PINT is the truth's timing engine and the tests' reference; it would otherwise fetch IERS
tables, clock files and the planetary kernel. Every user calls `setup_pint_offline()` first.
"""

from __future__ import annotations

import logging
import warnings

from ephemeris.offline import configure_astropy
from ephemeris.planets import de421_path

_READY: list = []


def setup_pint_offline() -> None:
    """Astropy downloads off, PINT's logging at ERROR, DE421 from skyfield-data (once per process)."""
    if _READY:
        return

    configure_astropy()
    warnings.filterwarnings("ignore", module=r"pint(\.|$)")   # PINT's notices, not ours
    logging.getLogger("pint").setLevel(logging.ERROR)
    import pint.logging
    from pint.solar_system_ephemerides import load_kernel

    pint.logging.setup(level="ERROR")
    load_kernel("de421", path=str(de421_path()))
    _READY.append(True)
