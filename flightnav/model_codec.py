"""Timing models as par-file text: the one codec of the uplink (`flightnav.load`) and of the
checkpoint (`flightnav.checkpoint`), so a restored table holds the bits an upload gave."""

from __future__ import annotations

from ephemeris.parfile import ParFile
from ephemeris.timing_model import TimingModel


def model_to_text(model) -> str:
    """A timing model as its par-file text (what goes up the link)."""
    return model.par.to_text()


def model_from_text(text: str):
    return TimingModel(ParFile.parse(text, source="<uplink>"))
