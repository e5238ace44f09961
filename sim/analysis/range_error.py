"""Analytic TOA uncertainty and range error (docs/physics.md section 4; Ray et al. 2008, as the paper).

    sigma_TOA = W / (2 SNR)
    SNR = Fx A pf T / sqrt( [Bx + Fx (1 - pf)] A T d + Fx A pf T )

W pulse width (s), d = W / P duty cycle, Fx pulsar photon flux (ph/cm^2/s, pulsed + unpulsed),
pf pulsed fraction, A effective area (cm^2), T observation time (s), Bx background in the
source region (ph/cm^2/s per cm^2 of effective area: sky inside the PSF or the collimator field
plus detector background; the unpulsed nebula of the Crab belongs in Fx (1 - pf) or Bx).
Range error = c sigma_TOA.
"""

from __future__ import annotations

import numpy as np

from ephemeris.constants import C_MPS


def snr(flux_ph_cm2_s, pulsed_fraction, duty_cycle, area_cm2, tobs_s, background_ph_cm2_s):
    """Pulse signal-to-noise ratio of the analytic formula (vectorised)."""
    fx = np.asarray(flux_ph_cm2_s, dtype=np.float64)
    pf = np.asarray(pulsed_fraction, dtype=np.float64)
    s = fx * area_cm2 * pf * tobs_s
    noise = (np.asarray(background_ph_cm2_s) + fx * (1.0 - pf)) * area_cm2 * tobs_s * duty_cycle
    return s / np.sqrt(noise + s)


def sigma_toa_s(flux_ph_cm2_s, pulsed_fraction, width_s, period_s, area_cm2, tobs_s,
                background_ph_cm2_s):
    """1-sigma TOA uncertainty W / (2 SNR) in seconds."""
    duty = np.asarray(width_s, dtype=np.float64) / np.asarray(period_s, dtype=np.float64)
    return np.asarray(width_s) / (2.0 * snr(flux_ph_cm2_s, pulsed_fraction, duty, area_cm2,
                                            tobs_s, background_ph_cm2_s))


def range_error_km(flux_ph_cm2_s, pulsed_fraction, width_s, period_s, area_cm2, tobs_s,
                   background_ph_cm2_s):
    """c sigma_TOA in km."""
    return C_MPS * sigma_toa_s(flux_ph_cm2_s, pulsed_fraction, width_s, period_s, area_cm2,
                               tobs_s, background_ph_cm2_s) / 1e3
