"""`xnav` configures astropy offline at astropy's first import (whoever imports it), and does not
import astropy itself."""

import subprocess
import sys
import textwrap


def _python(code: str) -> str:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], check=True,
                          capture_output=True, text=True).stdout


def test_astropy_is_configured_at_its_first_import_only():
    out = _python("""
        import sys
        from sim.cli.astropy_offline import configure_astropy_at_import
        configure_astropy_at_import()
        configure_astropy_at_import()
        print("astropy" in sys.modules)
        from astropy.time import Time
        from astropy.utils import data, iers
        import ephemeris.offline as offline
        print(offline._configured, data.conf.allow_internet, iers.conf.auto_download)
        """)
    assert out.split() == ["False", "True", "False", "False"]


def test_after_astropy_is_imported_it_is_configured_at_once():
    out = _python("""
        import astropy
        from sim.cli.astropy_offline import configure_astropy_at_import
        configure_astropy_at_import()
        from astropy.utils import data
        print(data.conf.allow_internet)
        """)
    assert out.split() == ["False"]
