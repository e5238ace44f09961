"""Reset and restore, and navigation faults: the navigator's methods around `flightnav.checkpoint`
and `flightnav.nav_fault_monitor` (a mixin of `flightnav.navigator.Navigator`, kept apart so that
the executive stays the cycle loop).

Cadence: with `checkpoint_every_cycles` = n > 0 the navigator builds a checkpoint after every
cycle whose successor index is a multiple of n (`last_checkpoint`; the host copies it to its
store). Restore: a fresh navigator from the same load document, `restore(blob, k_now)`: the
state at the checkpoint, then prediction only up to the cycle the reset ended. Anything but
CheckpointStatus.OK: the host cold-starts a fresh navigator from an uplinked state.
Counters: `n_restores` (carried in the checkpoint), `n_cold_starts`, `n_state_uplinks`,
`last_restore_status`; the first record after each carries RecordFlag.RESTORED / COLD_START.
"""

from __future__ import annotations

from flightnav import checkpoint as ck
from flightnav.model_codec import model_from_text, model_to_text
from flightnav.nav_fault_monitor import NavFaultMonitor
from flightnav.status import CheckpointStatus, RecordFlag, SuspectReason


class ResetRestoreMixin:
    """Checkpoint, restore, cold start and the navigation-fault response of the navigator."""

    def _init_reset_state(self):
        self.nav_monitor = NavFaultMonitor(len(self.pulsars))
        self.n_restores = 0             # restores from a checkpoint (kept in the checkpoint)
        self.n_cold_starts = 0          # cold starts after a refused checkpoint
        self.n_state_uplinks = 0        # states uplinked into a running navigator
        self.last_restore_status = -1   # CheckpointStatus of the last restore (-1 none)
        self.checkpoint_every_cycles = 0    # 0: no checkpoints; set by the host
        self.last_checkpoint = None     # the last blob built (the host stores it)
        self._pending_flags = 0         # RESTORED / COLD_START bits for the next record

    def _checkpoint_if_due(self):
        every = self.checkpoint_every_cycles
        if every > 0 and self.k % every == 0:
            self.last_checkpoint = self.checkpoint()

    def checkpoint(self, to_text=None) -> bytes:
        """The critical state as a checkpoint blob (header, JSON payload, CRC32).

        The same bytes as building everything afresh, with what does not change between
        checkpoints kept: the header's CRCs of the pulsar names and of the configuration (for
        these very objects) and, with the default codec, the par text of each timing-model
        object (models are replaced on upload, never altered)."""
        key = (self.pulsar_names, self.config)
        cached = getattr(self, "_ck_crcs", None)
        if cached is None or cached[0][0] is not key[0] or cached[0][1] is not key[1]:
            cached = self._ck_crcs = (key, (ck.pulsar_crc(key[0]), ck.config_crc(key[1])))
        state = ck.navigator_state(self, to_text or self._model_text)
        return ck.encode(state, self.n_filter, self.pulsar_names, self.config, crcs=cached[1])

    def _model_text(self, model) -> str:
        """model_to_text(model), kept per model object (identity checked: the cache holds the
        model, so its id cannot be reused meanwhile); bounded, cleared when it outgrows the
        table and its pending slots."""
        cache = getattr(self, "_ck_text", None)
        if cache is None:
            cache = self._ck_text = {}
        hit = cache.get(id(model))
        if hit is not None and hit[0] is model:
            return hit[1]
        text = model_to_text(model)
        if len(cache) > 64 + 8 * len(self.pulsar_names):      # bounded: start afresh
            cache.clear()
        cache[id(model)] = (model, text)
        return text

    def restore(self, blob, k_now=None, from_text=None, not_after=None) -> int:
        """Restore a checkpoint into this freshly built navigator, then carry it to cycle
        `k_now` (prediction only). Returns a CheckpointStatus; on anything but OK the host
        cold-starts a fresh navigator (`cold_start`). A checkpoint from after cycle `not_after`
        (or `k_now`), or with impossible contents behind a good CRC, is BAD_CONTENTS."""
        status, state = ck.decode(blob, self.n_filter, self.pulsar_names, self.config)
        limit = not_after if not_after is not None else k_now
        parsed = None
        if status == CheckpointStatus.OK:
            try:
                if ck.contents_ok(state, self.n_filter, len(self.pulsar_names), self._grid_s,
                                  limit, self.timing.pending_capacity):
                    parsed = ck.parse_models(state["timing"], from_text or model_from_text)
                if parsed is None:
                    status = CheckpointStatus.BAD_CONTENTS
            except (KeyError, TypeError, ValueError, IndexError, AttributeError, OverflowError):
                status = CheckpointStatus.BAD_PAYLOAD
        if status == CheckpointStatus.OK:
            try:
                ck.set_navigator_state(self, state, parsed)
            except (KeyError, TypeError, ValueError, IndexError, AttributeError, OverflowError):
                status = CheckpointStatus.BAD_PAYLOAD
        self.last_restore_status = int(status)
        if status == CheckpointStatus.OK:
            self.n_restores += 1
            self._pending_flags |= RecordFlag.RESTORED
            if k_now is not None:
                ck.catch_up(self, k_now)
        return status

    def cold_start(self, x0, P0, k_now: int, tdb_minus_tau_s: float, restore_status=-1):
        """Start at cycle `k_now` from an uplinked state (x0, P0 there; the ground's TDB - tau)."""
        ck.cold_start(self, x0, P0, k_now, tdb_minus_tau_s)
        self.n_cold_starts += 1
        self.last_restore_status = int(restore_status)
        self._pending_flags |= RecordFlag.COLD_START

    def reinitialise(self, x0, P0, tdb_minus_tau_s: float):
        """A state uplinked into the running navigator (e.g. after a navigation fault)."""
        ck.cold_start(self, x0, P0, self.k, tdb_minus_tau_s)
        self.n_state_uplinks += 1

    def _navigation_fault(self):
        """A run of gate rejections across pulsars: flag, count, inflate (nav_fault_monitor)."""
        t_s = self._grid_s(self.k_state)
        self.nav_monitor.respond(self.ekf.P, t_s - self._t_last_accept_s, t_s)
        tm = self.timing                              # the models were not at fault
        tm.consecutive_rejections[:] = 0
        tm.suspect[tm.suspect == SuspectReason.REJECTIONS] = SuspectReason.NONE
        self._cycle_status |= RecordFlag.NAV_FAULT
        self._cov_fault = True


def restart_navigator(build, blob, k_now: int, uplinks, ground_state, every_cycles: int):
    """A new navigator at cycle `k_now` after a reset, as every host does it.

    `build()` gives a fresh navigator from the load document; `blob` is the stored checkpoint
    (None: none stored). Restored: carried to `k_now` by prediction, and the uplinks sent since
    the checkpoint's cycle are to be sent again; refused (or absent): a fresh navigator
    cold-started from `ground_state(k_now)` -> (x0, P0, TDB - tau), and every uplink sent so far
    is to be sent again (the timing-model table). Returns (navigator, CheckpointStatus or -1,
    the checkpoint's cycle or -1, the uplink items to resend, in order); the caller sends them
    (and audits the codes).
    """
    nav = build()
    nav.checkpoint_every_cycles = int(every_cycles)
    status = -1
    if blob is not None:
        status = nav.restore(blob, not_after=k_now)     # at the checkpoint's own cycle
    if status == CheckpointStatus.OK:
        k_ck = nav.k
        ck.catch_up(nav, k_now)
        return nav, status, k_ck, [item for c, item in uplinks if k_ck <= c < k_now]
    nav = build()
    nav.checkpoint_every_cycles = int(every_cycles)
    x, P, i_s = ground_state(k_now)
    nav.cold_start(x, P, k_now, i_s, restore_status=status)
    return nav, status, -1, [item for c, item in uplinks if c < k_now]
