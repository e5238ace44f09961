"""The flight host's side of a restart: its checkpoint store, the restore, the link re-sync.

Store: the host writes each checkpoint blob the navigator builds (`Navigator.last_checkpoint`,
at the cadence the load gives, `checkpoint_every_cycles`) to one file, atomically: a temporary
file in the same directory, fsync, `os.replace`. A host killed mid-write leaves the previous
checkpoint whole. The file is the blob as `flightnav.checkpoint` lays it out (its own CRC and
version); the navigator checks it, the host only stores it.

Restart (`restart_host`): a new host process replaces one that died. It is told the first cycle
without a nav-solution record at the ground (`k_now`) and the ground's state uplink there (for a
cold start). With `flightnav.reset_restore.restart_navigator`, the one restart of every host,
it restores the stored checkpoint and carries it to `k_now` by prediction, or cold-starts; it
sends the uplinks again (audited); then it re-syncs the instrument link.

Re-sync: the instrument process lived on, and its link may still hold what it sent the dead host
(the rest of the cycle in progress). The host sends a sync request and drops everything before
the instrument's sync mark (counted as stale events), so that the cycle in progress at the kill
is served again and navigated once, by the new host. A sync mark lost on the link is asked for
again every `SYNC_RETRY_S`.
"""

from __future__ import annotations

import json
import os
import select
import sys
import time

import numpy as np

from flightnav.reset_restore import restart_navigator
from flightnav.status import CheckpointStatus

SYNC_RETRY_S = 1.0
SYNC_TOKEN_BASE = 0xFFFF0000        # far above any cycle number (runs are bounded)


def store_checkpoint(path, blob: bytes) -> None:
    """Write `blob` to `path` atomically (temp file, fsync, os.replace)."""
    path = os.fspath(path)
    tmp = path + ".tmp"
    with open(tmp, "wb") as fh:
        fh.write(blob)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


MAX_CHECKPOINT_BYTES = 64 * 1024**2     # a checkpoint of 100 pulsars' tables is ~1 MB


def load_checkpoint(path):
    """The stored blob, or None when there is none (never stored, unreadable, not a regular
    file or larger than MAX_CHECKPOINT_BYTES: a FIFO would hang the restart, a huge file fill
    memory); the restore then refuses nothing and the host cold-starts."""
    try:
        if not os.path.isfile(path) or os.path.getsize(path) > MAX_CHECKPOINT_BYTES:
            return None
        with open(path, "rb") as fh:
            return fh.read(MAX_CHECKPOINT_BYTES + 1)
    except OSError:
        return None


def restart_host(host, audit, lost) -> int:
    """Build `host.nav` for a restart (restore or cold start), resend the uplinks through
    `audit(nav)` (counting refusals), re-sync the link (raising `lost` when the instrument is
    gone); returns the first cycle to run. Writes the restart report (`report_path`)."""
    r = host.restart
    k_now = int(r["k_now"])
    gs = r["ground_state"]

    def ground_state(_k):
        return (np.array(gs["x"], dtype=np.float64), np.array(gs["P"], dtype=np.float64),
                float(gs["tdb_minus_tau_s"]))

    blob = load_checkpoint(host.checkpoint_path) if host.checkpoint_path else None
    nav, status, k_ck, resend = restart_navigator(host.build, blob, k_now, host.uplinks,
                                                  ground_state, host.checkpoint_every_cycles)
    host.nav = nav
    audited = audit(nav)
    refused0 = host.driver.counts["uplinks_refused"]
    for item in resend:
        audited.uplink(item)
    stale0 = host.driver.counts["events_stale"]
    sync_link(host, k_now, lost)
    name = "none" if status < 0 else CheckpointStatus(status).name
    report = {"k_now": k_now, "restore_status": int(status), "restore_status_name": name,
              "checkpoint_found": blob is not None, "checkpoint_cycle": int(k_ck),
              "cold_start": status != CheckpointStatus.OK, "uplinks_resent": len(resend),
              "uplinks_refused": host.driver.counts["uplinks_refused"] - refused0,
              "events_dropped_at_sync": host.driver.counts["events_stale"] - stale0}
    if r.get("report_path"):
        with open(r["report_path"], "w", encoding="utf-8") as fh:
            json.dump(report, fh)
    print(f"fsw_host: restarted at cycle {k_now}: checkpoint "
          + (f"of cycle {k_ck} restored" if k_ck >= 0 else f"refused ({name}): cold start"),
          file=sys.stderr)
    return k_now


def sync_link(host, k_now: int, lost=RuntimeError) -> None:
    """Drop what the instrument sent before a sync request (see the module docstring)."""
    drv = host.driver
    drv.current_cycle, drv.last_cycle_end = k_now, k_now - 1
    drv.awaiting_sync = True
    t_first = time.monotonic()
    limit_s = max(10.0, host.watchdog_s or 0.0)
    t = host.nav.cycle_window()[0]
    attempt = 0
    while drv.awaiting_sync:
        now = time.monotonic()
        if now - t_first > limit_s:
            raise lost(f"no sync mark from the instrument in {limit_s:g} s")
        drv.sync_token = SYNC_TOKEN_BASE + attempt
        attempt += 1
        try:
            host.cmd.write_all(host.writer_tc.sync_request(drv.sync_token, t))
        except OSError as exc:
            raise lost(f"sync request failed: {exc.strerror or exc}") from None
        while drv.awaiting_sync and time.monotonic() - now < SYNC_RETRY_S:
            drv.poll()
            if drv.counts["eof"]:
                raise lost("end of the instrument link during the re-sync")
            select.select([drv.fileno()], [], [], 0.05)
