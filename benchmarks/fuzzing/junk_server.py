"""Local TCP servers that answer like a broken dask scheduler: random bytes, an immediate close,
or silence (accept and never answer). `xnav ensemble --engine dask --scheduler ADDR` pointed at
one must give up with a one-line error within the case's timeout."""

from __future__ import annotations

import socket
import threading

import numpy as np

MODES = ("garbage", "close", "silent")


class JunkServers:
    """Context manager: one listening socket per mode on 127.0.0.1, served by daemon threads."""

    def __init__(self, seed: int = 7):
        self._rng = np.random.default_rng(seed)
        self._socks, self._stop = [], threading.Event()
        self.addresses = []

    def __enter__(self):
        for mode in MODES:
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.bind(("127.0.0.1", 0))
            s.listen(16)
            s.settimeout(0.5)
            self._socks.append(s)
            self.addresses.append(f"tcp://127.0.0.1:{s.getsockname()[1]}")
            threading.Thread(target=self._serve, args=(s, mode), daemon=True).start()
        return self

    def _serve(self, sock, mode):
        held = []
        while not self._stop.is_set():
            try:
                conn, _ = sock.accept()
            except (socket.timeout, OSError):
                continue
            if mode == "garbage":
                try:
                    conn.sendall(self._rng.integers(0, 256, 4096, dtype=np.uint8).tobytes())
                except OSError:
                    pass
                conn.close()
            elif mode == "close":
                conn.close()
            else:
                held.append(conn)                # silent: keep it open, say nothing
        for c in held:
            c.close()

    def __exit__(self, *exc):
        self._stop.set()
        for s in self._socks:
            s.close()
