"""The navigator's pulsar telecommands (flightnav/status.py CommandKind): SKIP_PULSAR leaves a
pulsar out of the round robin (aborting its dwell if it is the one observed), UNSKIP_PULSAR
brings it back, CLEAR_SUSPECT clears the suspect mark a run of its gate rejections set (its
dwells are refused MODEL_SUSPECT until then), and each answers UNKNOWN_PULSAR for a name not in
the catalogue.

The world is the minimal one of `test_navigator_executive` (20-cycle dwells, a one-cycle slew,
pulsars 0, 1, 2 in turn). References: the round robin's documented order (the next dwell is the
next pulsar not skipped; a command takes effect at the next cycle), and the timing-model
manager's rule (three consecutive gate rejections of one pulsar's dwells make it suspect,
tests/test_navigator_executive.py and flightnav/nav_fault_monitor.py's notes).
"""

from __future__ import annotations

import numpy as np

from flightnav import interfaces as itf
from flightnav.status import CommandKind, MeasCode, RecordFlag, SuspectReason, UplinkCode
from test_navigator_executive import (NAMES, Source, Truth, catalogue, eph, make_nav,  # noqa: F401
                                      run)


def _cmd(kind, pulsar):
    return itf.Command(kind, pulsar)


def test_skip_and_unskip_shape_the_round_robin(eph, catalogue):
    truth = Truth(eph, 6)
    nav, _ = make_nav(eph, catalogue, truth, seed=1)
    # cycle 5: skip pulsar 1 (not observed now); cycle 70: unskip it
    ups = {5: [_cmd(CommandKind.SKIP_PULSAR, NAMES[1])],
           70: [_cmd(CommandKind.UNSKIP_PULSAR, NAMES[1])]}
    recs = run(nav, Source(truth), 106, ups)
    tgt = recs["target"].tolist()
    assert tgt[:20] == [0] * 20 and tgt[20] == -1
    assert tgt[21:41] == [2] * 20 and tgt[41] == -1        # 1 passed over
    assert tgt[42:62] == [0] * 20 and tgt[62] == -1
    assert tgt[63:83] == [2] * 20                           # 1 skipped still at cycle 63
    # unskipped at cycle 70: back in its turn, after pulsar 0's (the round robin's next)
    assert tgt[84:104] == [0] * 20 and tgt[104] == -1 and tgt[105] == 1
    ends = np.flatnonzero(recs["status"] & RecordFlag.DWELL_END)
    assert recs["meas_pulsar"][ends].tolist() == [0, 2, 0, 2, 0]
    assert np.all(recs["meas_code"][ends] == MeasCode.ACCEPTED)


def test_skipping_the_observed_pulsar_aborts_its_dwell_and_starts_the_next(eph, catalogue):
    truth = Truth(eph, 3)
    nav, _ = make_nav(eph, catalogue, truth, seed=1)
    recs = run(nav, Source(truth), 30, {5: [_cmd(CommandKind.SKIP_PULSAR, NAMES[0])]})
    tgt = recs["target"].tolist()
    assert tgt[:5] == [0] * 5                      # cycles 0-4 observed pulsar 0
    assert tgt[5:25] == [1] * 20                   # then at once a whole dwell of pulsar 1
    ends = np.flatnonzero(recs["status"] & RecordFlag.DWELL_END)
    assert ends.tolist() == [24]                   # the aborted dwell ends nothing
    assert recs["meas_pulsar"][24] == 1 and recs["meas_code"][24] == MeasCode.ACCEPTED
    assert np.all(recs["meas_code"][:24] == MeasCode.NONE)


def test_unknown_pulsar_names_are_refused_by_every_pulsar_command(eph, catalogue):
    truth = Truth(eph, 1)
    nav, _ = make_nav(eph, catalogue, truth, seed=1)
    for kind in (CommandKind.CLEAR_SUSPECT, CommandKind.SKIP_PULSAR, CommandKind.UNSKIP_PULSAR):
        assert nav.uplink(_cmd(kind, "J9999+9999")) == UplinkCode.UNKNOWN_PULSAR
        assert nav.uplink(_cmd(kind, "")) == UplinkCode.UNKNOWN_PULSAR
    assert not nav.schedule.skip.any()
    for kind in (CommandKind.SKIP_PULSAR, CommandKind.UNSKIP_PULSAR, CommandKind.CLEAR_SUSPECT):
        assert nav.uplink(_cmd(kind, NAMES[2])) == UplinkCode.OK


def test_clear_suspect_returns_a_pulsar_its_own_rejections_made_suspect(eph, catalogue):
    truth = Truth(eph, 12)
    nav, toas = make_nav(eph, catalogue, truth, seed=4)
    toas[0].bias_s = {0: 3e-3, 1: 3e-3, 2: 3e-3}       # pulsar 0's first three dwells 900 km off
    n = 4 * 63 + 25
    recs = run(nav, Source(truth), n, {230: [_cmd(CommandKind.CLEAR_SUSPECT, NAMES[0])]})
    ends = np.flatnonzero(recs["status"] & RecordFlag.DWELL_END)
    assert ends.tolist() == [19 + 21 * j for j in range(13)]
    codes = recs["meas_code"][ends].tolist()
    pulsars = recs["meas_pulsar"][ends].tolist()
    assert pulsars == [0, 1, 2] * 4 + [0]
    # its three gate rejections (the others' dwells accepted between: no navigation fault)
    assert [codes[j] for j in (0, 3, 6)] == [MeasCode.GATE] * 3
    assert nav.nav_monitor.n_faults == 0
    assert codes[9] == MeasCode.MODEL_SUSPECT              # suspect: refused
    assert codes[12] == MeasCode.ACCEPTED                  # cleared at cycle 230: measured again
    assert all(codes[j] == MeasCode.ACCEPTED for j in range(13) if pulsars[j] != 0)
    assert nav.timing.suspect.tolist() == [SuspectReason.NONE] * 3
    assert nav.timing.consecutive_rejections.tolist() == [0, 0, 0]
