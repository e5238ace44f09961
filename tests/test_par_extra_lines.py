"""Lines of .par fields this project does not use ("irrelevant" keys such as DM, kept verbatim
in `ParFile.extra_lines`), as read and as converted from UNITS TCB.

References: the reader's rule (ephemeris/parfile.py, ParFile.parse): an irrelevant key's line is
kept verbatim as an extra line when it is not plain KEY VALUE, or when its key was already seen
(as an entry or as an extra line), so per-backend repeats load instead of being refused as
"given twice"; and the TCB rule of ephemeris/par_tcb.py (PINT's convert_tcb_tdb): DM is a
frequency, x_TDB = x_TCB K (K = 1 + 1.55051979176e-8), DMEPOCH an epoch,
t_TDB = (t_TCB - 43144.0003725) / K + 43144.0003725, with a line's comment kept as written.
The expected numbers are formed here with Decimal from those constants, not by the code.
"""

from __future__ import annotations

from decimal import Decimal, localcontext

import pytest

from ephemeris.parfile import ParFile, ParFileError

MINIMAL = ("PSR J0000+0000\nRAJ 12:00:00.0\nDECJ +10:00:00.0\nF0 100.0\nPEPOCH 55000.0\n")
K = 1 + Decimal("1.55051979176e-8")
MJD0 = Decimal("43144.0003725")


def test_a_repeated_irrelevant_key_is_kept_verbatim_not_refused():
    par = ParFile.parse(MINIMAL + "DM 10.5\nDM 11.25\n")
    assert par.entry("DM").value == "10.5"               # the first: an entry
    assert par.extra_lines == ("DM 11.25",)               # the repeat: verbatim
    # a key first seen on an extra line (not KEY VALUE) sends its plain repeat there too
    par = ParFile.parse(MINIMAL + "DMX 14.0 1 0.5\nDMX 15.0\n")
    assert "DMX" not in par
    assert par.extra_lines == ("DMX 14.0 1 0.5", "DMX 15.0")
    # a modelled key given twice is still refused, with the line of the first
    with pytest.raises(ParFileError, match=r"given twice \(first on line 4\)"):
        ParFile.parse(MINIMAL + "F0 101.0\n")


def test_tcb_conversion_of_extra_lines_scales_the_value_and_keeps_the_comment():
    text = (MINIMAL + "UNITS TCB\nDM 71.0 1 0.0003  # fitted 2019,   see notes\n"
            "DMEPOCH 55000.0 1 2\nJUMP -fe L-wide 0.5 1  # backend\n")
    par = ParFile.parse(text)
    dm, dmepoch, jump = par.extra_lines
    head, sep, comment = dm.partition("  #")
    assert sep and comment == " fitted 2019,   see notes"      # kept as written
    key, value, fit, unc = head.split(" ")
    assert (key, fit, unc) == ("DM", "1", "0.0003")
    with localcontext() as ctx:
        ctx.prec = 40
        assert abs(Decimal(value) / (Decimal("71.0") * K) - 1) < Decimal("1e-25")
        key, value, rest = dmepoch.split(" ", 2)
        want = (Decimal("55000.0") - MJD0) / K + MJD0
        assert key == "DMEPOCH" and rest == "1 2" and abs(Decimal(value) - want) < Decimal("1e-20")
    assert want < Decimal("55000.0") - Decimal("1.8e-4")   # the shift is real (~16 s)
    assert jump == "JUMP -fe L-wide 0.5 1  # backend"        # no rule for JUMP: as it was
