"""The [instrument] table: the simulated X-ray instrument.

The area, time resolution and dead time default to the instrument's own constructor defaults
(`sim.truth.instrument`, where each has its source), so each is written once; the instrument
keeps them for standalone use (`xnav toa`, Table 1). `sim.truth.world` turns these keys into the
instrument's attributes (area_cm2 -> effective_area_cm2, dead_time_us -> dead_time_ns).
"""

from __future__ import annotations

from sim.scenario.checks import divides_one_second_ns, one_of
from sim.scenario.key import Key, Section
from sim.truth.instrument import FocusingInstrument

_NOMINAL = FocusingInstrument()

INSTRUMENT = Section("The simulated X-ray instrument.", {
    "kind": Key(str, _NOMINAL.name, "-", check=one_of("focusing", "collimated"),
                meaning="`focusing` (telescope, background inside its PSF) or `collimated` "
                        "(background over its whole field)"),
    "area_cm2": Key(float, _NOMINAL.effective_area_cm2, "cm^2", lo=0, hi=1e5, lo_open=True,
                    meaning="effective area"),
    "time_resolution_ns": Key(int, _NOMINAL.time_resolution_ns, "ns",
                              check=divides_one_second_ns,
                              meaning="photon time quantum; must divide 1 s"),
    "dead_time_us": Key(float, _NOMINAL.dead_time_ns / 1e3, "us", lo=0, hi=1e6,
                        meaning="detector dead time after each event"),
    "background_scale": Key(float, 1.0, "-", lo=0, hi=1e6,
                            meaning="background over the instrument kind's nominal (1 = nominal)"),
    "xray_inputs": Key(str, "table1", "-", check=one_of("table1", "catalogue"),
                       meaning="pulsar X-ray fluxes: `table1` (effective inputs inferred from the "
                               "paper's Table 1, sim/data/xray_inputs.toml) or `catalogue` (the "
                               "public catalogue values)"),
})
