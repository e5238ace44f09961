"""The flight software behind a hardware-like boundary (hardware-in-the-loop stub).

- `ccsds`: CCSDS space-packet primary header (133.0-B) and CRC-16 packet error control.
- `event_packets`: the packets on the links (photon events, cycle-end marks, cycle requests,
  nav-solution and link-status telemetry) and a sequence-counting `PacketWriter`.
- `driver`: `InstrumentDriver`, the flight event-source port over a byte stream (socket, pipe,
  file-like): non-blocking reads into a preallocated ring, resynchronisation, fault counters.
- `faults`: seeded fault injection on the byte stream (drop, truncate, bit flip, garbage,
  duplicate, stall).
- `instrument_process`: the sim's fake instrument serving cycle requests over the link.
- `fsw_host`: the navigator's executive over the link, emitting telemetry (imports only
  `flightnav`, `ephemeris` and `hil_stub`).
- `fsw_restart`: the flight host's checkpoint file (atomic writes), its restore or cold start
  after a restart, and the re-sync of the instrument link.
- `harness`: `run_hil`, both processes over os.pipe or 127.0.0.1 TCP.
- `restart_plan`: the ground's side of flight-host kills and restarts (the scenario's reset days).
- `cli`: the `xnav hil` subcommand (registered through the `xnav.commands` entry point).
"""
