"""The onboard Chebyshev ephemeris: accuracy against DE421, its flight calls, its file format."""

from __future__ import annotations

import numpy as np
import pytest
from fakes import assert_velocity_is_position_derivative

from ephemeris import build_onboard
from ephemeris.constants import DAY_S, GM_M3S2
from ephemeris.onboard import (
    BUILD_COMMAND,
    STATUS_BAD_OUTPUT,
    STATUS_OK,
    STATUS_OUTSIDE_WINDOW,
    OnboardEphemeris,
    OnboardEphemerisFileError,
    OnboardEphemerisFileMissing,
    default_onboard,
)
from ephemeris.planets import GRAVITY_BODIES, default_de421
from ephemeris.timescales import MissionTime, TimeRangeError

# Product contract: 1 m and 1 mm/s. The layout was selected at 0.1 m and 0.1 mm/s; these bounds
# leave room for epochs the selection grid did not sample, and fail long before the contract does.
POS_TOL_M = 0.2
VEL_TOL_MPS = 1e-4


@pytest.fixture(scope="module")
def eph():
    return default_onboard()


@pytest.fixture(scope="module")
def epochs(eph):
    rng = np.random.default_rng(20260101)
    return rng.uniform(eph.start_s, eph.end_s, 4000)


def test_attributes_follow_the_interface(eph):
    assert eph.bodies == GRAVITY_BODIES
    assert eph.gm_m3s2.shape == (len(GRAVITY_BODIES),)
    assert np.array_equal(eph.gm_m3s2, [GM_M3S2[b] for b in GRAVITY_BODIES])
    assert eph.start_s == MissionTime.from_jd(2_461_041.5).to_seconds()      # 2026-01-01 TDB
    assert eph.end_s == MissionTime.from_jd(2_463_232.5).to_seconds()        # 2032-01-01 TDB
    assert isinstance(eph.start_s, float) and isinstance(eph.end_s, float)


def test_emrat_is_de421s_earth_moon_mass_ratio(eph):
    # DE421 EMRAT = 81.30056907; the GM values of constants give the same ratio to 1e-9.
    assert eph.emrat == pytest.approx(81.300_569_07, abs=1e-7)
    assert eph.emrat == pytest.approx(GM_M3S2["earth"] / GM_M3S2["moon"], rel=1e-9)


@pytest.mark.parametrize("body", GRAVITY_BODIES + ("emb",))
def test_matches_de421(eph, epochs, body):
    r, v = eph.posvel(body, epochs)
    r0, v0 = default_de421().posvel(body, epochs)
    assert np.max(np.linalg.norm(r - r0, axis=-1)) < POS_TOL_M
    assert np.max(np.linalg.norm(v - v0, axis=-1)) < VEL_TOL_MPS


def test_matches_de421_at_segment_boundaries(eph):
    # Independent per-segment fits meet at the boundaries: the worst place for interpolation.
    de = default_de421()
    for s in eph._series:
        edges = s.origin_s + np.arange(s.nseg + 1) * s.seg_len_s
        edges = edges[(edges >= eph.start_s) & (edges <= eph.end_s)]
        body = {"moon_geo": "moon"}.get(s.name, s.name)
        for t in (edges, np.nextafter(edges, -np.inf)):
            t = np.clip(t, eph.start_s, eph.end_s)
            r, v = eph.posvel(body, t)
            r0, v0 = de.posvel(body, t)
            assert np.max(np.linalg.norm(r - r0, axis=-1)) < POS_TOL_M, s.name
            assert np.max(np.linalg.norm(v - v0, axis=-1)) < VEL_TOL_MPS, s.name


def test_velocity_is_the_derivative_of_position(eph):
    # Epochs at least 1.5 d from any segment edge (all segment lengths are multiples of 8 d on one
    # grid), so the stencil never straddles two independently fitted segments.
    rng = np.random.default_rng(7)
    cell = 8 * DAY_S
    origin = eph._series[0].origin_s
    k = rng.integers(1, int((eph.end_s - origin) / cell) - 1, 300)
    t = origin + (k + 0.5) * cell + rng.uniform(-2.5, 2.5, k.size) * DAY_S
    assert_velocity_is_position_derivative(eph, GRAVITY_BODIES, t)


def test_earth_and_moon_share_the_de421_barycentre(eph, epochs):
    re = eph.position("earth", epochs)
    rm = eph.position("moon", epochs)
    remb = eph.position("emb", epochs)
    assert np.max(np.abs((eph.emrat * re + rm) / (1 + eph.emrat) - remb)) < 1e-3
    d = np.linalg.norm(rm - re, axis=-1)
    assert 3.56e8 < d.min() and d.max() < 4.07e8      # lunar perigee / apogee range


def test_scalar_vector_and_flight_paths_agree(eph, epochs):
    n = len(eph.bodies)
    r_into = np.empty((n, 3))
    v_into = np.empty((n, 3))
    p_into = np.empty((n, 3))
    for t in epochs[:50]:
        assert eph.posvel_into(float(t), r_into, v_into) == STATUS_OK
        assert eph.positions_into(float(t), p_into) == STATUS_OK
        assert np.array_equal(p_into, r_into)
        for i, body in enumerate(eph.bodies):
            r_s, v_s = eph.posvel(body, float(t))
            r_v, v_v = eph.posvel(body, np.array([t]))
            assert np.array_equal(r_s, r_into[i]) and np.array_equal(v_s, v_into[i])
            # Clenshaw (scalar) and explicit T_k sums (vector) differ only by rounding
            np.testing.assert_allclose(r_s, r_v[0], rtol=0, atol=1e-3)
            np.testing.assert_allclose(v_s, v_v[0], rtol=0, atol=1e-9)


def test_node_evaluator_matches_the_scalar_flight_path(eph, epochs):
    """The propagator's vectorised all-nodes call against M scalar calls: rounding only."""
    n = len(eph.bodies)
    ev = eph.node_evaluator(64)
    # nodes of a 40-day segment spanning several segments of every series, and random epochs
    nodes = eph.start_s + 1e3 + 40 * DAY_S * 0.5 * (1 - np.cos(np.linspace(0, np.pi, 49)))
    for t in (nodes, np.sort(np.asarray(epochs[:64], dtype=float))):
        out = np.full((64, n, 3), np.nan)
        assert ev.positions_into(t, out) == STATUS_OK
        one = np.empty((n, 3))
        for j, tj in enumerate(t):
            assert eph.positions_into(float(tj), one) == STATUS_OK
            np.testing.assert_allclose(out[j], one, rtol=0, atol=2e-3)
        assert np.all(np.isnan(out[len(t):]))      # rows past the epochs untouched


def test_node_evaluator_statuses(eph):
    n = len(eph.bodies)
    ev = eph.node_evaluator(8)
    out = np.zeros((8, n, 3))
    t = eph.start_s + np.arange(8) * 3600.0
    assert ev.positions_into(t, out) == STATUS_OK
    bad = t.copy()
    bad[3] = np.nan
    assert ev.positions_into(bad, out) == STATUS_OUTSIDE_WINDOW
    assert ev.positions_into(t - 7200.0, out) == STATUS_OUTSIDE_WINDOW
    assert ev.positions_into(np.append(t, t[-1] + 1), out) == STATUS_BAD_OUTPUT   # > max_nodes
    assert ev.positions_into(t, np.zeros((7, n, 3))) == STATUS_BAD_OUTPUT
    assert ev.positions_into(t, np.zeros((8, n, 2))) == STATUS_BAD_OUTPUT
    assert ev.positions_into(t[:0], out) == STATUS_BAD_OUTPUT


def test_shapes_and_time_types(eph):
    t0 = 9.0e8
    r, v = eph.posvel("mars", t0)
    assert r.shape == v.shape == (3,)
    t = np.full((2, 3), t0) + np.arange(6).reshape(2, 3) * DAY_S
    r2, v2 = eph.posvel("mars", t)
    assert r2.shape == v2.shape == (2, 3, 3)
    mt = MissionTime.from_seconds(t)
    r3, v3 = eph.posvel("mars", mt)
    assert np.array_equal(r3, r2) and np.array_equal(v3, v2)
    r4, _ = eph.posvel("mars", np.float64(t0))
    np.testing.assert_allclose(r4, r, rtol=0, atol=1e-3)
    assert eph.posvel("mars", np.array([]))[0].shape == (0, 3)


def test_unknown_body(eph):
    with pytest.raises(ValueError, match="unknown body 'vulcan'.*sun"):
        eph.posvel("vulcan", 9.0e8)


@pytest.mark.parametrize("t", [-1.0, 1.0, np.nan])
def test_outside_window_raises_for_user_calls(eph, t):
    # -1/+1: one second before the start / after the end
    t_s = {-1.0: eph.start_s - 1.0, 1.0: eph.end_s + 1.0}.get(t, t)
    with pytest.raises(TimeRangeError, match="outside the onboard ephemeris window.*2026-01-01"):
        eph.posvel("sun", t_s)
    with pytest.raises(TimeRangeError, match="onboard_de421_2026_2032.npz"):
        eph.posvel("sun", np.array([9.0e8, t_s]))


def test_window_ends_are_inside(eph):
    for t in (eph.start_s, eph.end_s):
        r, _ = eph.posvel("earth", t)
        r0, _ = default_de421().posvel("earth", t)
        assert np.linalg.norm(r - r0) < POS_TOL_M


def test_flight_calls_return_status_and_leave_outputs_untouched(eph):
    n = len(eph.bodies)
    r = np.full((n, 3), 7.0)
    v = np.full((n, 3), 7.0)
    for t in (eph.start_s - 1e-3, eph.end_s + 1e-3, np.nan, np.inf, -np.inf):
        assert eph.positions_into(t, r) == STATUS_OUTSIDE_WINDOW
        assert eph.posvel_into(t, r, v) == STATUS_OUTSIDE_WINDOW
        assert np.all(r == 7.0) and np.all(v == 7.0)
    assert eph.positions_into(eph.end_s, r) == STATUS_OK
    assert eph.posvel_into(eph.start_s, r, v) == STATUS_OK
    assert np.all(np.isfinite(r)) and np.all(np.isfinite(v))


def test_flight_calls_reject_wrong_output_arrays(eph):
    n = len(eph.bodies)
    good = np.zeros((n, 3))
    for bad in (np.zeros((n - 1, 3)), np.zeros((n, 3, 1)), [[0.0] * 3] * n, None):
        assert eph.positions_into(9.0e8, bad) == STATUS_BAD_OUTPUT
        assert eph.posvel_into(9.0e8, good, bad) == STATUS_BAD_OUTPUT
        assert eph.posvel_into(9.0e8, bad, good) == STATUS_BAD_OUTPUT
    assert np.all(good == 0.0)


# ---- the file: format checks and bit-for-bit reproducibility ---------------------------------

def _arrays(path):
    with np.load(path, allow_pickle=False) as npz:
        return {k: npz[k] for k in npz.files}


def test_missing_file_names_the_file_and_the_builder(tmp_path):
    path = tmp_path / "nope.npz"
    with pytest.raises(OnboardEphemerisFileMissing) as exc:
        OnboardEphemeris.load(path)
    assert str(path) in str(exc.value) and BUILD_COMMAND in str(exc.value)
    assert isinstance(exc.value, FileNotFoundError)


def test_truncated_file_is_rejected(tmp_path, eph):
    path = tmp_path / "cut.npz"
    path.write_bytes(eph.path.read_bytes()[:5000])
    with pytest.raises(OnboardEphemerisFileError, match=f"cut.npz: unreadable.*{BUILD_COMMAND}"):
        OnboardEphemeris.load(path)


def test_edited_coefficient_fails_the_digest(tmp_path, eph):
    arrays = _arrays(eph.path)
    arrays["coef_mars"][3, 1, 2] += 1e-3
    path = tmp_path / "edited.npz"
    build_onboard.write_npz(path, arrays)
    with pytest.raises(OnboardEphemerisFileError, match="digest mismatch"):
        OnboardEphemeris.load(path)


def test_missing_entry_and_wrong_version(tmp_path, eph):
    arrays = _arrays(eph.path)
    del arrays["coef_moon_geo"]
    path = tmp_path / "partial.npz"
    build_onboard.write_npz(path, arrays)
    with pytest.raises(OnboardEphemerisFileError, match="missing entries coef_moon_geo"):
        OnboardEphemeris.load(path)
    arrays = _arrays(eph.path)
    arrays["format_version"] = np.array(99)
    arrays["digest"] = np.array(build_onboard.content_digest(arrays))
    build_onboard.write_npz(path, arrays)
    with pytest.raises(OnboardEphemerisFileError, match="format version 99"):
        OnboardEphemeris.load(path)


def test_short_segment_range_rebuilds_bit_for_bit(eph):
    kernel = build_onboard._Kernel()
    try:
        for name, (length_days, degree) in build_onboard.LAYOUT.items():
            s = eph._s[name]
            assert s.seg_len_s == length_days * DAY_S and s.n == degree + 1
            idx = np.arange(5, 8)
            coef = build_onboard.fit_segments(kernel, name, length_days, degree, idx)
            assert np.array_equal(coef, s.coef[idx]), name
    finally:
        kernel.close()


def test_full_rebuild_reproduces_the_committed_file(tmp_path, eph):
    out = build_onboard.build(tmp_path / "rebuilt.npz")
    assert out.read_bytes() == eph.path.read_bytes()


def test_layout_is_the_surveys_choice(tmp_path):
    """The committed layout is what the measurement selects (fewest numbers within tolerance)."""
    import io

    kernel = build_onboard._Kernel()
    table = io.StringIO()
    try:
        best = build_onboard.survey(kernel, out=table)
    finally:
        kernel.close()
    assert {k: v[:2] for k, v in best.items()} == build_onboard.LAYOUT
    for name, (_, _, _, dr, dv) in best.items():
        assert dr <= build_onboard.POSITION_TOL_M and dv <= build_onboard.VELOCITY_TOL_MPS
    # the printed table marks each chosen layout with its own position and velocity errors
    for name, (length, degree, size, dr, dv) in best.items():
        row = next(ln for ln in table.getvalue().splitlines()
                   if ln.startswith("*") and ln.split()[1] == name and f"degree {degree:2d}" in ln)
        assert f"numbers {size:6d}" in row and f"pos {dr:.2e} m  vel {dv:.2e} m/s" in row, row
        # the count is what the committed product stores for the series (x, y, z coefficients)
        assert size == default_onboard()._s[name].coef.size, name


def test_data_file_is_small(eph):
    assert eph.path.stat().st_size < 1_000_000
