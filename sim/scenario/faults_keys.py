"""The [faults] table: faults injected into the run (instrument gaps, shifted dwells,
flight-computer resets) and the ground's answer to a navigation fault."""

from __future__ import annotations

import sim.scenario.limits as lim
from sim.scenario.checks import dwell_indices, gap_list, non_negative_days, one_of
from sim.scenario.key import Key, Section

FAULTS = Section(
    "Injected faults: instrument gaps, dwells whose photon times are shifted, flight-computer "
    "resets (restore from a checkpoint or cold start).", {
        "instrument_gaps_days": Key("gaplist", (), "day", check=gap_list,
                                    meaning="instrument off: list of [start_day, end_day]"),
        "outlier_dwells": Key("intlist", (), "-", check=dwell_indices,
                              meaning="indices of dwells whose event times are shifted"),
        "outlier_shift_us": Key(float, 200.0, "us", lo=-1e6, hi=1e6,
                                meaning="shift applied to those dwells' event times"),
        "reset_days": Key("floatlist", (), "day", check=non_negative_days,
                          meaning="flight-computer resets: new navigator from the load document, "
                                  "then the checkpoint"),
        "reset_checkpoint": Key(str, "last", "-", check=one_of("last", "corrupted", "none"),
                                meaning="at a reset: last (restore the last checkpoint), corrupted "
                                        "(its bytes damaged: refused, cold start), none (cold "
                                        "start)"),
        "checkpoint_every_days": Key(float, 1.0, "day", lo=0.01, hi=lim.MAX_DAYS,
                                     meaning="checkpoint cadence of the navigator (rounded to "
                                             "whole cycles)"),
        # any value: a negative one switches the uplink off
        "state_uplink_after_nav_fault_days": Key(float, 1.0, "day",
                                                 meaning="ground state uplink this long after a "
                                                         "navigation-fault flag (< 0: never)"),
    })
