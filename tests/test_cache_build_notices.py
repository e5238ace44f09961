"""A first run is not silent while the disk caches build: each miss says what it builds, once."""

import io
import logging
from pathlib import Path

import pytest

from sim.loop.progress import show_cache_builds
from sim.truth import pint_phase
from sim.truth.disk_cache import announce_build


def test_build_notices_are_printed_once_per_miss_and_the_handler_is_installed_once():
    stream = io.StringIO()
    log = logging.getLogger("xnav.build")
    before = list(log.handlers), log.propagate, log.level
    try:
        show_cache_builds(stream)
        show_cache_builds(stream)
        announce_build("building X", Path("/c"))
        assert stream.getvalue() == "xnav: building X (once: cached in /c)\n"
    finally:
        log.handlers[:], log.propagate, log.level = before[0], before[1], before[2]


def test_a_pint_table_miss_announces_the_pulsar_before_pint_starts(monkeypatch, caplog):
    class Stop(Exception):
        pass

    def no_pint(path):
        raise Stop

    monkeypatch.setattr(pint_phase, "load_pint_model", no_pint)
    loader = pint_phase._BlockLoader("x.par", "PSR X\n", "J0000+0000", 600, use_cache=False)
    with caplog.at_level(logging.INFO, logger="xnav.build"), pytest.raises(Stop):
        loader.block(60928)
    assert [r.getMessage() for r in caplog.records] == [
        f"building the PINT truth phase of J0000+0000 from MJD 60928 (once: cached in "
        f"{pint_phase.cache_dir()})"]
