"""Navigator's initial-state guards, each bad x0 / P0 alone, beside accepted shapes.

Reference: the ConfigError messages of the navigator's filter initialisation: x0 must have
NAV_STATE_DIM (9) elements; P0 must be square with at least n_state rows (its leading block is
used); P0 symmetric positive definite and x0, P0 finite (NavEKF.initialise's contract).
"""

import numpy as np
import pytest

from flightnav.config import ConfigError, NavigatorConfig


@pytest.fixture(scope="module")
def parts():
    from ephemeris.onboard import OnboardEphemeris
    from ephemeris.pulsars import load_catalogue
    cat = load_catalogue()
    cfg = NavigatorConfig()
    return cfg, [cat[n] for n in cfg.schedule.pulsars], OnboardEphemeris.load_default()


def _x0():
    x0 = np.zeros(9)
    x0[0], x0[4], x0[8] = 1.5e11, 3.0e4, 1.0
    return x0


def _P0(n=9):
    return np.diag(np.r_[np.full(3, 1e6), np.full(3, 1.0), 100.0, 1e-6, 0.01, np.ones(max(n - 9, 0))])


@pytest.mark.parametrize("case, words", [
    ("x0_short", "x0 must have 9 elements"), ("x0_long", "x0 must have 9 elements"),
    ("P0_few_rows", "P0 must be square with at least"), ("P0_not_square", "P0 must be square"),
    ("P0_1d", "P0 must be square"), ("x0_nan", "not finite"), ("P0_inf", "not finite"),
    ("P0_not_pd", "not symmetric positive definite")])
def test_each_bad_initial_state_alone_is_refused(parts, case, words):
    from flightnav.navigator import Navigator
    x0, P0 = _x0(), _P0()
    if case == "x0_short":
        x0 = x0[:8]
    elif case == "x0_long":
        x0 = np.r_[x0, 0.0]
    elif case == "P0_few_rows":
        P0 = P0[:7, :7]                                # n_state is 8 by default
    elif case == "P0_not_square":
        P0 = np.hstack([P0, np.zeros((9, 1))])
    elif case == "P0_1d":
        P0 = np.diag(P0)
    elif case == "x0_nan":
        x0[3] = np.nan
    elif case == "P0_inf":
        P0[2, 2] = np.inf
    else:
        P0[0, 1] = P0[1, 0] = 2e6                      # correlation 2: not positive definite
    with pytest.raises((ConfigError, IndexError), match=words):
        Navigator(parts[0], parts[1], parts[2], x0, P0)


@pytest.mark.parametrize("n", [8, 9, 12])
def test_a_good_initial_state_is_flown(parts, n):
    # the default configuration does not estimate the SRP scale: n_state 8, so an 8 x 8 P0 (the
    # documented least) and larger ones are accepted and their leading 8 x 8 block used
    from flightnav.navigator import Navigator
    nav = Navigator(parts[0], parts[1], parts[2], _x0(), _P0(max(n, 9))[:n, :n])
    assert nav.n_state == 8
    np.testing.assert_array_equal(nav.ekf.x[:8], _x0()[:8])
    np.testing.assert_array_equal(np.diag(nav.ekf.P)[:8], np.diag(_P0())[:8])
