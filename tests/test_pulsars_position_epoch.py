"""The position epoch of a pulsar built from its files: POSEPOCH, or PEPOCH when absent.

Truth: the epochs as written in the .par text (read here by splitting the lines, not by our
reader) and the TEMPO / TEMPO2 / PINT convention that a model without POSEPOCH refers its
position and proper motion to PEPOCH. B1937+21's file (POSEPOCH = PEPOCH = 55321.0) is edited
so that POSEPOCH is 1000.25 days later (the two cannot be confused), then to drop it.
"""

import shutil
from decimal import Decimal

import pytest

from ephemeris.pulsars import get_pulsar, pulsar_from_files
from ephemeris.timescales import MissionTime

NAME = "B1937+21"


def _files(directory, lines):
    directory.mkdir()
    src = get_pulsar(NAME).par.source
    par = directory / f"{NAME}.par"
    par.write_text("\n".join(lines) + "\n", encoding="utf-8")
    prof = directory / f"{NAME}.prof"
    shutil.copy(str(src).replace("/pulsars/", "/profiles/").replace(".par", ".prof"), prof)
    return par, prof


def _epoch(mjd: Decimal) -> MissionTime:
    whole = int(mjd)
    return MissionTime.from_mjd(whole, float(mjd - whole))


def _seconds_between(a: MissionTime, b: MissionTime) -> float:
    n, f = a.diff_parts(b)
    return float(n) + float(f)


@pytest.mark.parametrize("with_posepoch", [True, False])
def test_position_epoch_is_posepoch_else_pepoch(tmp_path, with_posepoch):
    text = open(get_pulsar(NAME).par.source, encoding="utf-8").read().splitlines()
    lines = [ln for ln in text if ln.split()[:1] != ["POSEPOCH"]]
    pepoch = next(Decimal(ln.split()[1]) for ln in lines if ln.split()[:1] == ["PEPOCH"])
    posepoch = pepoch + Decimal("1000.25")
    if with_posepoch:
        lines.append(f"POSEPOCH {posepoch}")
    psr = pulsar_from_files(*_files(tmp_path / "par", lines))
    want = _epoch(posepoch if with_posepoch else pepoch)
    # MJD -> MissionTime is exact to well below 1 us at these epochs
    assert abs(_seconds_between(psr.posepoch, want)) < 1e-6
