"""Manoeuvres.command's guards, each bad field alone, the burn table's capacity at its bound,
and `due` at the burn epoch.

Reference: `command`'s docstring ("Queue a commanded burn (UPLINK_* code)"): a burn is a finite
3-vector dv at a finite epoch not in the past, at most BURN_TABLE_CAPACITY (16) queued, else
UplinkCode.BAD_MANOEUVRE; `due`: "A burn ... is due at the cycle boundary t_s" (its epoch <= t_s).
No TCM epochs are configured, so no targeter is built.
"""

import math
import types

import pytest

from flightnav.config import NavigatorConfig
from flightnav.manoeuvres import BURN_TABLE_CAPACITY, Manoeuvres
from flightnav.status import UplinkCode

NOW = 1000.0


def _burns():
    return Manoeuvres(NavigatorConfig(), None, False, 0.0)


def _cmd(dv=(0.1, -0.2, 0.05), epoch=NOW + 60.0):
    return types.SimpleNamespace(dv_mps=dv, epoch_s=epoch)


@pytest.mark.parametrize("cmd", [_cmd(dv=(0.1, 0.2)), _cmd(dv=(0.1, 0.2, 0.3, 0.4)),
                                 _cmd(dv=(0.1, math.nan, 0.0)), _cmd(dv=(math.inf, 0.0, 0.0)),
                                 _cmd(epoch=math.nan), _cmd(epoch=math.inf),
                                 _cmd(epoch=NOW - 1e-3)])
def test_each_bad_field_alone_is_bad_manoeuvre(cmd):
    b = _burns()
    assert b.command(cmd, NOW) == UplinkCode.BAD_MANOEUVRE
    assert not b.due(1e12)


def test_a_burn_now_is_accepted_and_due_at_its_epoch_not_before():
    b = _burns()
    assert b.command(_cmd(epoch=NOW), NOW) == UplinkCode.OK
    assert not b.due(NOW - 1e-3) and b.due(NOW)


def test_the_table_holds_exactly_its_capacity_and_the_earliest_is_due_first():
    b = _burns()
    for k in range(BURN_TABLE_CAPACITY):
        assert b.command(_cmd(epoch=NOW + 100.0 - k), NOW) == UplinkCode.OK
    assert b.command(_cmd(epoch=NOW + 500.0), NOW) == UplinkCode.BAD_MANOEUVRE
    earliest = NOW + 100.0 - (BURN_TABLE_CAPACITY - 1)
    assert not b.due(earliest - 1e-3) and b.due(earliest)
