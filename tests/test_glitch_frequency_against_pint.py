"""A glitch's frequency terms (GLF0, GLF1, GLF2, GLF0D) in the model's frequency, against the
rate of PINT's phase.

Truth: PINT's glitch model (independent implementation): the rate of its SSB phase, differenced
over +-200 s (PINT's long-double MJD limits that rate to ~2e-10 Hz), at epochs after the
glitches. The probe's GLF2_1 is raised to 1e-21 Hz/s^2 so that its frequency term, GLF2 dt^2 / 2
(1e-8 .. 1e-7 Hz 450-650 days after the glitch), is far above that resolution.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pint")

from ephemeris.constants import DAY_S  # noqa: E402
from ephemeris.parfile import ParFile  # noqa: E402
from ephemeris.timescales import MissionTime  # noqa: E402
from ephemeris.timing_model import TimingModel  # noqa: E402
from sim.ground import par_pint  # noqa: E402

PROBE = (Path(__file__).parent / "data" / "par_probes" / "glitches.par").read_text()


def test_glitch_frequency_terms_are_the_rate_of_pints_phase():
    par_pint.setup_pint_offline()
    text = PROBE.replace("GLF2_1         1.0e-24", "GLF2_1 1.0e-21")
    assert "GLF2_1 1.0e-21" in text
    model = TimingModel(ParFile.parse(text))
    days = np.linspace(58250.0, 58450.0, 6)
    whole = np.floor(days)
    mjd_i, mjd_f = whole.astype(np.int64), days - whole
    h_s = 200.0
    kp, fp, _ = par_pint.pint_phase(text, mjd_i, mjd_f + h_s / DAY_S)
    km, fm, _ = par_pint.pint_phase(text, mjd_i, mjd_f - h_s / DAY_S)
    rate = ((kp - km).astype(np.float64) + (fp - fm)) / (2.0 * h_s)
    ours = model.frequency_hz(MissionTime.from_mjd(mjd_i, mjd_f))
    assert np.max(np.abs(ours - rate)) < 1e-9
    # the GLF2 term is what is tested: without it (the probe's 1e-24) the frequency moves by
    # GLF2 dt^2 / 2 >= 1e-8 Hz at these epochs (GLEP_1 = 57800.25)
    small = TimingModel(ParFile.parse(PROBE)).frequency_hz(MissionTime.from_mjd(mjd_i, mjd_f))
    assert np.min(np.abs(ours - small)) > 1e-8
