"""The world's X-ray sources: each pulsar's flux, pulsed fraction and width as the photons see them.

'table1' (default) uses the effective fluxes of sim/data/xray_inputs.toml, inferred from the
analytic focusing column of the paper's Table 1 only; 'catalogue' uses the public catalogue values.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

INPUTS_PATH = Path(__file__).resolve().parents[1] / "data" / "xray_inputs.toml"


INPUTS_PATH = Path(__file__).resolve().parents[1] / "data" / "xray_inputs.toml"


def load_xray_inputs(path=INPUTS_PATH) -> dict:
    """{pulsar name: record} from the effective-inputs TOML."""
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    try:
        return data["pulsars"]
    except KeyError:
        raise ValueError(f"{path}: no [pulsars] table") from None


def template_floor(profile) -> float:
    """Minimum of a pulse template (its mean is 1): the share of its photons that is flat."""
    return float(np.min(profile.evaluate(np.arange(8192) / 8192.0)))


def pulsar_inputs(pulsar, inputs: str = "table1") -> dict:
    """X-ray inputs used for a pulsar.

    Returns flux_ph_cm2_s, width_s, pulsed_fraction_analytic (the published meaning: share of
    the photons above the light curve's minimum, what the analytic formula takes) and
    pulsed_fraction (the share of the photons drawn from the template, what the event
    generators take). A broad template has a floor f_min (J0437-4715's thermal pulse: 0.5), and
    its floor photons are as unpulsed as the rest, so pulsed_fraction =
    pulsed_fraction_analytic / (1 - f_min), at most 1. For the narrow templates the two agree to
    better than 1%.
    """
    if inputs == "catalogue":
        fx, pf, w = pulsar.flux_ph_cm2_s, pulsar.pulsed_fraction, pulsar.width_s
    elif inputs == "table1":
        rec = load_xray_inputs().get(pulsar.name)
        if rec is None:
            raise KeyError(f"no effective X-ray inputs for {pulsar.name} in {INPUTS_PATH}")
        fx, pf = float(rec["flux_ph_cm2_s"]), float(rec["pulsed_fraction"])
        w = float(rec["width_ms"]) * 1e-3
    else:
        raise ValueError(f"unknown inputs {inputs!r}: expected 'table1' or 'catalogue'")
    share = min(1.0, pf / (1.0 - template_floor(pulsar.profile)))
    return {"flux_ph_cm2_s": fx, "pulsed_fraction": share, "pulsed_fraction_analytic": pf,
            "width_s": w}
