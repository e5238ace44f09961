"""Navigation-fault monitor: a run of missed pulses across pulsars is the filter's fault.

A missed pulse is a dwell rejected by the gate, whose TOA found no pulse (TOA_FAILED) or found
one that does not fit the template (TEMPLATE_MISMATCH, a partly smeared pulse): after an
unannounced 10 m/s manoeuvre most dwells fail the second or third way, not the first (measured on the
cruise: the 3.3e-8 Doppler error drifts the folded phase by more than a B1937+21 period over a
5e4 s dwell, so the pulse smears out).

One pulsar's dwells failing the gate in a row says its timing model no longer predicts the pulse
(the timing-model manager marks it suspect). Consecutive gate rejections of dwells of DIFFERENT
pulsars say the state estimate is wrong (an unannounced manoeuvre, a thruster leak): every pulsar
disagrees with it at once. The round robin observes the pulsars in turn, so the filter's fault
shows after `run_length` dwells, before any one pulsar reaches the manager's own run (3 of its
dwells), and the monitor then clears the pulsars' rejection runs: the models were not at fault.

Response (counted in `n_faults`, epoch of the last in `last_fault_s`, RecordFlag.NAV_FAULT and
Health.FAULT in that cycle's record): the covariance is inflated by an unknown velocity change
of `dv_sigma_mps` per axis since the last accepted measurement (position by dv * elapsed time),
so that the filter stops trusting a lost estimate. Where that spread exceeds the pulsars'
cycle-ambiguity limit the dwells are refused until a state is uplinked (the host's ground fix,
`Navigator.reinitialise`): with one detector observing one pulsar at a time, the integer cycles
of the lost interval cannot be resolved onboard (`flightnav.snapshot` needs simultaneous phases).
A run ends at an accepted measurement; other refusals (no model, too few events, ambiguity)
neither extend nor end it.
"""

from __future__ import annotations

import numpy as np

from flightnav.status import MeasCode

# consecutive missed pulses (gate, TOA_FAILED or TEMPLATE_MISMATCH) ... Three, not two: on the
# default cruise a consistent filter misses B1821-24's faint pulse in 12 % of its dwells (54 of 460) and
# gate-rejects 0.3 % of all dwells, and a run of two fired a false fault at day 164 (B1821-24 not
# found, then one J0437-4715 outlier at NIS 15); after a manoeuvre every pulsar misses, so three
# costs one dwell of detection time
RUN_LENGTH = 3
MIN_PULSARS = 2             # ... of at least this many distinct pulsars
DV_SIGMA_MPS = 10.0         # unknown velocity change assumed at a declared fault (per axis)


class NavFaultMonitor:
    """Counts runs of gate rejections across pulsars and inflates the covariance at a fault."""

    def __init__(self, n_pulsars: int, run_length: int = RUN_LENGTH,
                 min_pulsars: int = MIN_PULSARS, dv_sigma_mps: float = DV_SIGMA_MPS):
        self.run_length = int(run_length)
        self.min_pulsars = int(min_pulsars)
        self.dv_sigma_mps = float(dv_sigma_mps)
        self.run = 0                                   # consecutive missed pulses
        self.in_run = np.zeros(int(n_pulsars), dtype=bool)
        self.n_faults = 0
        self.last_fault_s = float("nan")

    def report(self, pulsar: int, code: int) -> bool:
        """One dwell's outcome; True when it completes a navigation fault."""
        if code == MeasCode.ACCEPTED:
            self.run = 0
            self.in_run[:] = False
            return False
        if code not in (MeasCode.GATE, MeasCode.TOA_FAILED, MeasCode.TEMPLATE_MISMATCH):
            return False
        self.run += 1
        self.in_run[pulsar] = True
        if self.run >= self.run_length and int(self.in_run.sum()) >= self.min_pulsars:
            self.run = 0
            self.in_run[:] = False
            self.n_faults += 1
            return True
        return False

    def respond(self, P, elapsed_s: float, t_s: float) -> None:
        """Inflate the covariance P (in place) for a declared fault at TDB `t_s`, `elapsed_s`
        after the last accepted measurement."""
        self.last_fault_s = float(t_s)
        var_v = self.dv_sigma_mps ** 2
        var_r = var_v * max(float(elapsed_s), 0.0) ** 2
        for a in range(3):
            P[a, a] += var_r
            P[3 + a, 3 + a] += var_v

    # -- checkpoint -------------------------------------------------------------------------------
    def state(self) -> dict:
        return {"run": int(self.run), "in_run": [bool(v) for v in self.in_run],
                "n_faults": int(self.n_faults), "last_fault_s": float(self.last_fault_s)}

    def set_state(self, d: dict) -> None:
        self.run = int(d["run"])
        self.in_run[:] = d["in_run"]
        self.n_faults = int(d["n_faults"])
        self.last_fault_s = float(d["last_fault_s"])
