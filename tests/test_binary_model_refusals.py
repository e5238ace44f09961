"""The binary models' refusals (FB series, ORBWAVE terms, STIGMA, BT's Shapiro keys) name the
file, the line and the field, in one line, when the timing model is built.

Truth: the error-message spec (README "Inputs we refuse"; ParFileError's form "<file>, line <n>:
field <key>: <reason>") and the rules of PINT the README cites: FB0..FBn without gaps and no
PBDOT beside them (the derivative is FB1), ORBWAVE terms only on ELL1-family orbits, as pairs
C0/S0 .. Cn/Sn, with ORBWAVE_OM and ORBWAVE_EPOCH, FB0/FB1 at most and no PBDOT; a positive
STIGMA; BT has no Shapiro delay. Lines are counted in the test's own text.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ephemeris.parfile import ParFile, ParFileError
from ephemeris.timing_model import TimingModel

PROBES = Path(__file__).parent / "data" / "par_probes"


def _probe(name):
    return (PROBES / name).read_text()


def _without(text, *keys):
    return "".join(ln + "\n" for ln in text.splitlines() if ln.split()[:1] not in [[k] for k in keys])


def _line_of(text, key):
    return next(n for n, ln in enumerate(text.splitlines(), 1) if ln.split()[:1] == [key])


ORBWAVE = _probe("orbwave.par")
CASES = [
    # (text, key named, key of the line (None: no line), reason)
    (_without(_probe("fb_orbit.par"), "FB1"), "FB2", None,
     "orbital frequencies must be FB0..FBn without gaps, got [0, 2]"),
    (_probe("fb_orbit.par") + "PBDOT 1e-12\n", "PBDOT", "PBDOT",
     "not used with FB0..: give the orbital frequency derivative as FB1"),
    (_probe("fb_orbit_dd.par") + "ORBWAVE_OM 1e-7\nORBWAVE_EPOCH 58010\nORBWAVEC0 1e-4\n"
     "ORBWAVES0 2e-4\n", "ORBWAVE_OM", "ORBWAVE_OM",
     "ORBWAVE terms with binary model DD: PINT models them for the ELL1 family only"),
    (ORBWAVE.replace("ORBWAVES1 ", "ORBWAVES2 "), "ORBWAVE_OM", "ORBWAVE_OM",
     "ORBWAVE pairs must be ORBWAVEC0/ORBWAVES0 .. n without gaps, got C [0, 1] and S [0, 2]"),
    (_without(ORBWAVE, "ORBWAVE_OM"), "ORBWAVE_OM", "ORBWAVE_EPOCH",
     "missing, required by ORBWAVE terms"),
    (_without(ORBWAVE, "ORBWAVE_EPOCH"), "ORBWAVE_EPOCH", "ORBWAVE_OM",
     "missing, required by ORBWAVE terms"),
    (ORBWAVE + "PBDOT 1e-12\n", "PBDOT", "PBDOT",
     "not used with ORBWAVE terms (PINT ignores it): the waves are the orbital phase's "
     "wander; give FB0/FB1 for a secular change"),
    (_without(ORBWAVE, "PB") + "FB0 1.4e-5\nFB1 1e-20\nFB2 1e-30\n", "FB2", None,
     "ORBWAVE terms take FB0 and FB1 only (as PINT)"),
    (_probe("ell1h_stigma.par").replace("STIGMA         0.6", "STIGMA 0.0"), "STIGMA", "STIGMA",
     "must be positive"),
    (_probe("bt.par") + "M2 0.3\n", "M2", "M2",
     "binary model BT has no Shapiro delay; use DD for M2/SINI"),
    (_probe("bt.par") + "SINI 0.5\n", "SINI", "SINI",
     "binary model BT has no Shapiro delay; use DD for M2/SINI"),
]


@pytest.mark.parametrize("text,key,line_key,reason", CASES,
                         ids=[f"{c[1]}-{i}" for i, c in enumerate(CASES)])
def test_a_binary_refusal_names_file_line_and_field(text, key, line_key, reason):
    with pytest.raises(ParFileError) as err:
        TimingModel(ParFile.parse(text, source="orbit.par"))
    line = None if line_key is None else _line_of(text, line_key)
    where = "orbit.par" if line is None else f"orbit.par, line {line}"
    assert (err.value.source, err.value.line, err.value.key) == ("orbit.par", line, key)
    assert str(err.value) == f"{where}: field {key}: {reason}"
