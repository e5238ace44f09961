"""Offline by construction: astropy must never reach the network.

Every entry point (the `xnav` command, the test suite, each ground-side module that uses astropy)
calls `configure_astropy()` before astropy touches time scales. IERS tables are not needed:
TDB-TT comes from ERFA's analytic series, UTC-TAI from ERFA's built-in leap-second table.
"""

_configured = False


def configure_astropy() -> None:
    """Switch astropy's IERS and leap-second downloads off (idempotent)."""
    global _configured
    if _configured:
        return
    # lazy: importing this module stays free of astropy (ephemeris.timescales, which the flight
    # software imports, imports it); only the call needs astropy
    from astropy.utils import data as astropy_data
    from astropy.utils import iers

    astropy_data.conf.allow_internet = False
    iers.conf.auto_download = False
    iers.conf.auto_max_age = None
    iers.conf.iers_degraded_accuracy = "warn"
    # Use ERFA's bundled leap seconds; never try to refresh the table from the network.
    try:
        iers.conf.iers_leap_second_auto_url = ""
        iers.conf.ietf_leap_second_auto_url = ""
    except AttributeError:  # older astropy without these options
        pass
    _configured = True
