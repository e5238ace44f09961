"""Pulsar proper motion in truth and flight (issue 10).

Reference for the truth direction: astropy's `SkyCoord.apply_space_motion` (an implementation
independent of ours) from the .par's RAJ/DECJ/PMRA/PMDEC/PX at POSEPOCH. The flight tests are
closed-loop consistency checks: the filter's own NIS and the truth NEES against their chi-square
95% intervals (scipy), on a short piece of the default cruise.
"""

import numpy as np
import pytest

from ephemeris.constants import AU_M, C_MPS, DAY_S
from ephemeris.timescales import MissionTime
from sim.scenario.specs import truth_spec
from sim.truth import instrument
from sim.scenario import schema as scenario
from sim.truth.photons import PhotonSource
from sim.truth.world import build_world

J0437 = "J0437-4715"


def _astropy_direction(par, t_tdb_s):
    """SSB -> pulsar unit vector at TDB epoch t_tdb_s (s since J2000), from astropy."""
    import astropy.units as u
    from astropy.coordinates import SkyCoord
    from astropy.time import Time

    from ephemeris.offline import configure_astropy

    configure_astropy()
    c = SkyCoord(par["RAJ"], par["DECJ"], unit=(u.hourangle, u.deg), frame="icrs",
                 pm_ra_cosdec=par.get_float("PMRA") * u.mas / u.yr,
                 pm_dec=par.get_float("PMDEC") * u.mas / u.yr,
                 distance=(1.0 / par.get_float("PX")) * u.kpc, radial_velocity=0.0 * u.km / u.s,
                 obstime=Time(par.get_float("POSEPOCH"), format="mjd", scale="tdb"))
    t = Time(2451545.0, t_tdb_s / DAY_S, format="jd", scale="tdb")
    moved = c.apply_space_motion(new_obstime=t)
    return np.asarray(moved.cartesian.xyz.value / moved.distance.value, dtype=np.float64)


def _truth_direction_of_first_dwell(monkeypatch, **truth):
    """The direction the photon generator's craft-to-SSB transfer uses, per node, in the first
    dwell of J0437-4715 on the default cruise (captured at `true_ssb_delay_s`)."""
    seen = []
    real = instrument.true_ssb_delay_s

    def spy(r_m, r_sun_m, n_hat, distance_m):
        seen.append(np.array(n_hat, copy=True))
        return real(r_m, r_sun_m, n_hat, distance_m)

    monkeypatch.setattr(instrument, "true_ssb_delay_s", spy)
    # 60 days into the cruise (it starts in November 2026): January 2027
    scn = scenario.load_default().replace(scenario={"days": 2.0}, schedule={"pulsars": [J0437]},
                                          trajectory={"cruise_offset_days": 60.0}, truth=truth)
    world = build_world(truth_spec(scn))
    t_start = world.t0 + 100.0
    PhotonSource(truth_spec(scn), world).cycle_events(J0437, t_start, t_start + scn.filter.cycle_s)
    return world, t_start, seen[0]


def test_truth_direction_of_j0437_in_2027_moves_by_its_proper_motion(monkeypatch):
    """Truth: the J0437-4715 direction at the photon epochs (2027) is the astropy-propagated
    one, 3.9 arcsec from its POSEPOCH (1999) direction."""
    world, t_start, n_nodes = _truth_direction_of_first_dwell(monkeypatch, astrometric_error=False)
    psr = world.pulsars[J0437]
    t_s = float(t_start.to_seconds())
    assert 2027.0 < 2000.0 + t_s / (365.25 * DAY_S) < 2027.2
    n_ref = _astropy_direction(psr.par, t_s)
    n_first = np.atleast_2d(n_nodes)[0]
    moved_arcsec = np.degrees(np.arccos(min(1.0, float(n_ref @ psr.unit_vector_icrf)))) * 3600
    print(f"astropy: moved {moved_arcsec:.3f} arcsec since POSEPOCH")
    assert 3.7 < moved_arcsec < 4.1
    err_rad = np.linalg.norm(n_first - n_ref)
    delay_err_ns = err_rad * 1.5 * AU_M / C_MPS * 1e9
    print(f"truth vs astropy: {err_rad:.3e} rad = {delay_err_ns:.3f} ns of delay at 1.5 AU")
    assert delay_err_ns < 1.0          # measured 2.5e-16 rad (both: constant space velocity)


def test_truth_direction_moves_within_the_dwell_and_switch_restores_posepoch(monkeypatch):
    """Within a 5e4 s dwell J0437-4715 moves by 1 us of delay at 1.5 AU (> 10 ns: per node,
    not per dwell); `[truth] proper_motion = false` gives back the POSEPOCH direction."""
    world, t_start, n_nodes = _truth_direction_of_first_dwell(monkeypatch, astrometric_error=False)
    n_nodes = np.atleast_2d(n_nodes)
    spread_rad = np.max(np.linalg.norm(n_nodes - n_nodes[0], axis=-1))
    spread_ns = spread_rad * 1.5 * AU_M / C_MPS * 1e9
    print(f"within the dwell: {spread_ns:.1f} ns at 1.5 AU")
    assert 500.0 < spread_ns < 2000.0
    world, _, n_old = _truth_direction_of_first_dwell(monkeypatch, astrometric_error=False,
                                                      proper_motion=False)
    n_old = np.atleast_2d(n_old)
    assert np.max(np.abs(n_old - world.pulsars[J0437].unit_vector_icrf)) < 1e-15


def _short_cruise(days, flight_pm):
    from sim.loop.closed_loop import simulate

    scn = scenario.load_default().replace(scenario={"days": days},
                                          filter={"proper_motion": flight_pm})
    res = simulate(scn)
    rec = res.records
    i_j0437 = list(scn.schedule.pulsars).index(J0437)
    mine = rec["meas_pulsar"] == i_j0437
    from flightnav.status import MeasCode

    acc = mine & (rec["meas_code"] == MeasCode.ACCEPTED)
    gate = mine & (rec["meas_code"] == MeasCode.GATE)
    return res.summary, int(acc.sum()), int(gate.sum())


def _inside(s):
    lo, hi = s["nis_interval_95"]
    nees_ok = 0.5 * s["nees_dof"] <= s["nees_mean"] <= 2.0 * s["nees_dof"]
    return lo <= s["nis_mean"] <= hi and nees_ok


@pytest.mark.slow
def test_flight_without_proper_motion_is_inconsistent_with_it_consistent():
    """25 days of the default cruise, truth with proper motion: a flight without it rejects
    J0437-4715's dwells and its NIS/NEES leave their intervals; with it, both are inside."""
    s_off, acc_off, gate_off = _short_cruise(25.0, False)
    print("flight without PM:", s_off["nis_mean"], s_off["nis_interval_95"], s_off["nees_mean"],
          s_off["measurements_rejected"], "J0437 accepted", acc_off, "gated", gate_off)
    assert not _inside(s_off)
    assert gate_off > acc_off
    s_on, acc_on, gate_on = _short_cruise(25.0, True)
    print("flight with PM:", s_on["nis_mean"], s_on["nis_interval_95"], s_on["nees_mean"],
          s_on["measurements_rejected"], "J0437 accepted", acc_on, "gated", gate_on)
    assert _inside(s_on)
    assert acc_on > gate_on


def test_flight_direction_from_the_current_uploaded_model_else_the_catalogue():
    """Flight: `DirectionStates.at_epoch` gives the catalogue direction moved to the epoch, and
    after `use_model` the uploaded par's own RAJ/DECJ/PMRA/PMDEC/POSEPOCH, both against astropy;
    without `proper_motion` the POSEPOCH direction stays."""
    from types import SimpleNamespace

    from ephemeris.parfile import ParFile
    from ephemeris.pulsars import load_catalogue
    from flightnav.direction_states import DirectionStates

    psr = load_catalogue()[J0437]
    t_s = float((MissionTime.from_seconds(0.0) + 27.0 * 365.25 * DAY_S).to_seconds())
    ds = DirectionStates([psr], 9, estimate=True, proper_motion=True)
    ds.at_epoch(0, t_s)
    to_ns = 1.5 * AU_M / C_MPS * 1e9
    assert np.linalg.norm(ds.n_hat[0] - _astropy_direction(psr.par, t_s)) * to_ns < 1.0
    # an uploaded fit with other astrometry (RA 0.1 s later, other PMs and POSEPOCH)
    text = psr.par.to_text()
    lines = []
    for line in text.splitlines():
        key = line.split()[0] if line.split() else ""
        repl = {"RAJ": "RAJ 04:37:15.8865145", "PMRA": "PMRA 100.0", "PMDEC": "PMDEC -60.0",
                "POSEPOCH": "POSEPOCH 55000.0"}
        lines.append(repl.get(key, line))
    fitted = ParFile.parse("\n".join(lines) + "\n", source="<fit>")
    model = SimpleNamespace(par=fitted)
    ds.use_model(0, model)
    ds.at_epoch(0, t_s)
    n_ref = _astropy_direction(fitted, t_s)
    assert np.linalg.norm(ds.n_hat[0] - n_ref) * to_ns < 1.0
    assert np.linalg.norm(ds.n_hat[0] - _astropy_direction(psr.par, t_s)) * to_ns > 1e5
    off = DirectionStates([psr], 9, estimate=True, proper_motion=False)
    off.use_model(0, model)
    off.at_epoch(0, t_s)
    assert np.array_equal(off.n_hat[0], psr.unit_vector_icrf)
