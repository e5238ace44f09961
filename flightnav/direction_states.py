"""Pulsar-direction error states: two constant small angles per pulsar with a catalogue error.

The catalogue position error (POSERR, up to 6 mas for B1821-24: 4.4 km of range at 1.5 AU) is a
constant bias of each pulsar's measurements, not white noise. With
`FilterConfig.direction_error_states` the filter carries, per pulsar with a position error, the
angles (a, b) rad along the sky basis (e_ra, e_dec) of its catalogue direction
(`ephemeris.frames.sky_basis`), appended after the navigation states with prior sigma POSERR
per axis. The true direction is n + a e_ra + b e_dec, so the predicted SSB time is late by
-(a e_ra + b e_dec).r / c: the measurement row's entries are -(e_ra . r), -(e_dec . r).

Proper motion (`FilterConfig.proper_motion`): the catalogue direction n is the one at POSEPOCH
moved linearly along the sky basis by the proper motion to each dwell's mid epoch (`at_epoch`),
from the astrometry of the pulsar's current uploaded timing model when it has one (`use_model`),
else the catalogue's. J0437-4715 moves 3.9 arcsec from 1999 to 2027: ~10 ms of delay at 1.5 AU.
"""

from __future__ import annotations

import math

import numpy as np

from ephemeris.frames import icrf_unit_vector, sky_basis
from ephemeris.par_astrometry import equatorial_astrometry
from flightnav.measurement import MAS_TO_RAD

_MAS_YR_TO_RAD_S = MAS_TO_RAD / (365.25 * 86_400.0)


class DirectionStates:
    """Catalogue directions, their sky bases and the filter indices of their angle states.

    Parameters
    ----------
    pulsars : sequence
        Objects with `unit_vector_icrf`, optionally `ra_rad`, `dec_rad`, `pos_err_mas`.
    first_index : int
        Filter index of the first angle state (the navigation-state count).
    estimate : bool
        Carry the angle states (`FilterConfig.direction_error_states`).
    proper_motion : bool
        Move the directions by their proper motion (`posepoch`, `pm_ra_cosdec_rad_s`,
        `pm_dec_rad_s` of the pulsar, or of the uploaded model's par) in `at_epoch`.
    """

    def __init__(self, pulsars, first_index: int, estimate: bool, proper_motion: bool = False):
        n_p = len(pulsars)
        self.n_hat = np.array([np.asarray(p.unit_vector_icrf, dtype=np.float64) for p in pulsars])
        self.proper_motion = bool(proper_motion)
        self.n_pos = self.n_hat.copy()                     # direction at POSEPOCH
        self.posepoch_s = np.array([float(p.posepoch.to_seconds()) if hasattr(p, "posepoch")
                                    else 0.0 for p in pulsars])
        self.pm_rad_s = np.array([(float(getattr(p, "pm_ra_cosdec_rad_s", 0.0)),
                                   float(getattr(p, "pm_dec_rad_s", 0.0))) for p in pulsars])
        self.pm_rad_s = self.pm_rad_s.reshape(n_p, 2)
        self._model_id = [0] * n_p                         # id() of the model in use, 0 none
        self.pos_err_mas = np.array([float(getattr(p, "pos_err_mas", 0.0) or 0.0)
                                     for p in pulsars])
        self.e_ra = np.zeros((n_p, 3))
        self.e_dec = np.zeros((n_p, 3))
        self.index = np.full(n_p, -1, dtype=np.int64)     # filter index of angle a, -1 none
        self._n_dir = np.zeros(3)                          # work: an estimated direction
        n_filter = int(first_index)
        for i, p in enumerate(pulsars):
            nh = self.n_hat[i]
            ra = float(getattr(p, "ra_rad", math.atan2(nh[1], nh[0])))
            dec = float(getattr(p, "dec_rad", math.asin(max(-1.0, min(1.0, nh[2])))))
            self.e_ra[i], self.e_dec[i] = sky_basis(ra, dec)
            if estimate and self.pos_err_mas[i] > 0.0:
                self.index[i] = n_filter
                n_filter += 2
        self.n_filter = n_filter

    def use_model(self, i: int, model) -> None:
        """Take pulsar i's astrometry (RAJ/DECJ or ELONG/ELAT, PMs, POSEPOCH) from its current
        uploaded timing model; once per new model (the par is parsed then, not per dwell)."""
        par = getattr(model, "par", None)
        if not self.proper_motion or par is None or id(model) == self._model_id[i]:
            return

        if not (("RAJ" in par and "DECJ" in par) or ("ELONG" in par and "ELAT" in par)):
            return                        # a model without astrometry: keep the catalogue's
        astro = equatorial_astrometry(par)
        self._model_id[i] = id(model)
        self.n_pos[i] = icrf_unit_vector(astro.ra_rad, astro.dec_rad)
        self.e_ra[i], self.e_dec[i] = sky_basis(astro.ra_rad, astro.dec_rad)
        self.pm_rad_s[i, 0] = astro.pmra_cosdec_mas_yr * _MAS_YR_TO_RAD_S
        self.pm_rad_s[i, 1] = astro.pmdec_mas_yr * _MAS_YR_TO_RAD_S
        key = "POSEPOCH" if "POSEPOCH" in par else "PEPOCH"
        self.posepoch_s[i] = float(par.get_mjd(key).to_seconds())

    def at_epoch(self, i: int, t_s: float) -> None:
        """Move pulsar i's catalogue direction (in place) to TDB epoch t_s (s since J2000)."""
        if not self.proper_motion:
            return
        dt_s = float(t_s) - self.posepoch_s[i]
        a_rad, b_rad = dt_s * self.pm_rad_s[i, 0], dt_s * self.pm_rad_s[i, 1]
        n = self.n_hat[i]
        for c in range(3):
            n[c] = self.n_pos[i, c] + a_rad * self.e_ra[i, c] + b_rad * self.e_dec[i, c]
        n /= math.sqrt(float(n @ n))

    def set_prior(self, P) -> None:
        """Prior variances (POSERR per sky axis, rad^2) of the angle states into P."""
        for i, j in enumerate(self.index):
            if j >= 0:
                P[j, j] = P[j + 1, j + 1] = (self.pos_err_mas[i] * MAS_TO_RAD) ** 2

    def estimated(self, i: int, x) -> np.ndarray:
        """Pulsar i's direction as currently estimated: the catalogue direction turned by the
        angle states in x (the catalogue direction itself when it has none). Work array."""
        j = self.index[i]
        if j < 0:
            return self.n_hat[i]
        n_dir = self._n_dir
        a_rad, b_rad = float(x[j]), float(x[j + 1])
        for c in range(3):
            n_dir[c] = self.n_hat[i, c] + a_rad * self.e_ra[i, c] + b_rad * self.e_dec[i, c]
        n_dir /= math.sqrt(float(n_dir @ n_dir))
        return n_dir

    def fill_row(self, i: int, r_m, row) -> bool:
        """Measurement-row entries of pulsar i's angle states at craft position r_m (m);
        False (row untouched) when it has none."""
        j = self.index[i]
        if j < 0:
            return False
        row[j] = -float(self.e_ra[i] @ r_m)
        row[j + 1] = -float(self.e_dec[i] @ r_m)
        return True
