"""The .par plausibility limits at their documented bounds, and the remedy their refusals name.

Truth: the documented values of `ephemeris.par_keys.LIMITS` (README "Plausibility limits"; the
comments of PLAUSIBLE: both ends inclusive unless high_open, where the bound itself is refused:
e = 1 is the parabola), and the error-message spec (README "Inputs we refuse": one line naming
the file and the field; ParFileError: "<file>, line <n>: field <key>: <reason>"). A refusal that
says `--par-limit NAME=LOW:HIGH if real` must name a limit that exists, spelled as
`overridden_limits` and the CLI take it, and moving that limit must let the same file read.
The values are written with repr(), which reads back as the same float.
"""

from __future__ import annotations

import math
import re

import pytest

from ephemeris.par_keys import (GLITCH_LIMITS, LIMITS, PLAUSIBLE, ParFileError,
                                overridden_limits, plausibility_violation)
from ephemeris.parfile import ParFile

BASE = "PSR J1000+2000\nRAJ 10:00:00.0\nDECJ +20:00:00.0\nF0 100.0\nPEPOCH 58000\n"
BASE_LINES = BASE.count("\n")
REMEDY = re.compile(r"--par-limit (\w+)=LOW:HIGH if (the value is )?real")


def _below(x):
    return math.nextafter(x, -math.inf)


def _above(x):
    return math.nextafter(x, math.inf)


@pytest.mark.parametrize("key", sorted(PLAUSIBLE))
def test_each_plausible_key_is_accepted_on_its_bounds_and_refused_past_them(key):
    low, high, high_open, _ = PLAUSIBLE[key]
    value_low = low if key != "NHARMS" else 1.0         # NHARMS must also be an integer
    assert plausibility_violation(key, value_low) is None
    assert plausibility_violation(key, _below(low)) is not None
    if high_open:
        assert plausibility_violation(key, high) is not None
        assert plausibility_violation(key, _below(high) if key != "NHARMS" else 99.0) is None
    else:
        assert plausibility_violation(key, high) is None
    assert plausibility_violation(key, _above(high)) is not None
    assert plausibility_violation(key, math.nan) is not None


@pytest.mark.parametrize("name", sorted(GLITCH_LIMITS))
def test_each_glitch_limit_is_closed_and_applies_to_every_glitch_index(name):
    low, high, _ = GLITCH_LIMITS[name]
    for key in (f"{name}_1", f"{name}_12"):
        assert plausibility_violation(key, low) is None
        assert plausibility_violation(key, high) is None
        assert plausibility_violation(key, _below(low)) is not None
        assert plausibility_violation(key, _above(high)) is not None
    assert plausibility_violation(name, _above(high)) is None    # not a glitch key: no index


def test_glitch_frequency_steps_are_bounded_relative_to_f0_inclusive():
    ratio = LIMITS["GLF0"][1]
    f0 = 100.0
    for key in ("GLF0_1", "GLF0D_3"):
        for sign in (1.0, -1.0):
            assert plausibility_violation(key, sign * ratio * f0, f0) is None
            why = plausibility_violation(key, sign * _above(ratio * f0), f0)
            assert why is not None and "--par-limit GLF0=0:RATIO if real" in why
    assert plausibility_violation("GLF0_1", 10 * ratio * f0, None) is None   # no F0: no bound


def test_orbwave_amplitudes_are_bounded_by_one_orbit_inclusive():
    for key in ("ORBWAVEC0", "ORBWAVES7"):
        assert plausibility_violation(key, 1.0) is None and plausibility_violation(key, -1.0) is None
        assert plausibility_violation(key, _above(1.0)) is not None
        assert plausibility_violation(key, _below(-1.0)) is not None


# (extra lines after BASE whose last line breaks the limit, the key named, the limit's name,
# the refused value as written, a value on the bound that reads)
CASES = [
    ("F0", "F0", "F0", repr(_above(LIMITS["F0"][1])), repr(LIMITS["F0"][1])),
    ("F1", "F1", "F1", repr(_above(LIMITS["F1"][1])), repr(LIMITS["F1"][1])),
    ("F1", "F1", "F1", repr(_below(LIMITS["F1"][0])), repr(LIMITS["F1"][0])),
    ("POSEPOCH", "POSEPOCH", "MJD", repr(_above(LIMITS["MJD"][1])), repr(LIMITS["MJD"][1])),
    ("POSEPOCH", "POSEPOCH", "MJD", repr(_below(LIMITS["MJD"][0])), repr(LIMITS["MJD"][0])),
    ("WAVE_OM 0.1\nWAVE1 0.0", "WAVE1", "WAVE", repr(_above(LIMITS["WAVE"][1])),
     repr(LIMITS["WAVE"][1])),
    ("BINARY BT\nT0 58000\nECC 0.1\nOM 1\nA1 1\nPB", "PB", "PB", repr(_above(LIMITS["PB"][1])),
     repr(LIMITS["PB"][1])),
    ("GLEP_1 58000\nGLTD_1", "GLTD_1", "GLTD", repr(_above(LIMITS["GLTD"][1])),
     repr(LIMITS["GLTD"][1])),
]


def _text(extra, value):
    if extra in ("F0",):                 # replace BASE's own F0 line (line 4)
        return BASE.replace("F0 100.0", f"F0 {value}"), 4
    return BASE + f"{extra} {value}\n", BASE_LINES + extra.count("\n") + 1


@pytest.mark.parametrize("extra,key,name,bad,edge", CASES,
                         ids=[f"{c[2]}-{c[3]}" for c in CASES])
def test_a_refusal_names_file_line_field_and_a_remedy_that_works(extra, key, name, bad, edge):
    ParFile.parse(_text(extra, edge)[0], source="edge.par")         # on the bound: read
    text, line = _text(extra, bad)
    with pytest.raises(ParFileError) as err:
        ParFile.parse(text, source="x.par")
    msg = str(err.value)
    assert "\n" not in msg
    assert (err.value.source, err.value.line, err.value.key) == ("x.par", line, key)
    assert msg.startswith(f"x.par, line {line}: field {key}: ")
    assert bad in msg or repr(abs(float(bad))) in msg or f"{abs(float(bad)):g}" in msg
    remedy = REMEDY.search(msg)
    assert remedy is not None, msg
    assert remedy.group(1) == name and name in LIMITS
    with overridden_limits({name: (-1e30, 1e30)}):
        ParFile.parse(text, source="x.par")                         # the remedy works
