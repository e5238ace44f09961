"""Hostile inputs, the network: nothing may download, and no peer may hold or crash a command.

- A .par file with a TZRSITE PINT does not know: PINT asked astropy for its site registry
  (a download; offline, a URLError traceback). Now refused by name, and any download attempt
  fails the test (astropy's download_file and urllib's urlopen are replaced by tripwires).
- A dask "scheduler" that is a plain socket: one that accepts and never speaks held
  `xnav ensemble` for ever (the client's timeout bounds the connect only), one that answers
  garbage raised struct.error. Truth: a socket server written here; and a real dask scheduler
  (a LocalCluster of one thread) still connects through the same path.
"""

from __future__ import annotations

import socket
import threading
import time

import pytest

from sim.cli import main
from sim.loop import engines
from sim.loop.engines import EngineError
from cli_errors import one_line_error


@pytest.fixture
def no_downloads(monkeypatch):
    import urllib.request

    import astropy.utils.data

    def tripwire(*args, **kwargs):
        raise AssertionError(f"a download was attempted: {args[:1]}")
    monkeypatch.setattr(astropy.utils.data, "download_file", tripwire)
    monkeypatch.setattr(urllib.request, "urlopen", tripwire)


PAR_UNKNOWN_SITE = ("PSR J0000+0000\nF0 100\nPEPOCH 55000\nRAJ 01:00:00\nDECJ 10:00:00\n"
                    "TZRMJD 55000\nTZRSITE qqq\nTZRFRQ 1400\n")


@pytest.mark.parametrize("action", ["convert", "check"])
def test_unknown_tzrsite_is_refused_without_a_download(tmp_path, capsys, no_downloads, action):
    par = tmp_path / "site.par"
    par.write_text(PAR_UNKNOWN_SITE)
    argv = (["par", "convert", str(par), "--out", str(tmp_path / "out.par")] if action == "convert"
            else ["par", "check", str(par), "--against-pint"])
    err = one_line_error(capsys, argv)
    assert "site.par" in err and "TZRSITE" in err and "'qqq' is not an observatory" in err
    assert not (tmp_path / "out.par").exists()


def test_known_tzrsite_still_converts(tmp_path, capsys, no_downloads):
    # the control: the same file at the GBT (a site in PINT's own list) converts offline
    par = tmp_path / "gbt.par"
    par.write_text(PAR_UNKNOWN_SITE.replace("qqq", "gbt"))
    assert main(["par", "convert", str(par), "--out", str(tmp_path / "out.par")]) == 0
    assert "TZRSITE" in (tmp_path / "out.par").read_text()


# ---- dask peers ----------------------------------------------------------------------------------

needs_dask = pytest.mark.skipif(not engines.dask_available(), reason="dask not installed")


class _FakePeer:
    """A TCP server on localhost that accepts and then stays silent, or sends garbage."""

    def __init__(self, garbage: bool):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.garbage, self.conns = garbage, []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(conn)
            if self.garbage:           # a length prefix far too large, then HTTP-ish noise
                conn.sendall(b"\x08" + b"\x00" * 7 + b"HTTP/1.1 200 OK garbage\r\n" * 40)

    def close(self):
        for c in self.conns:
            c.close()
        self.sock.close()


@needs_dask
@pytest.mark.parametrize("garbage,why", [(False, "no dask scheduler answered"),
                                         (True, "error")])
def test_a_socket_that_is_not_a_scheduler_is_a_boundedone_line_error(monkeypatch, garbage, why):
    monkeypatch.setattr(engines, "SCHEDULER_TIMEOUT_S", 1.0)    # the bound, shortened for the test
    peer = _FakePeer(garbage)
    t0 = time.perf_counter()
    try:
        with pytest.raises(EngineError, match=rf"{peer.address}: not reachable within 1 s") as e:
            engines.map_members(engines.demo_member, [engines.Job((1, 10), 1, 1.0)],
                                engine="dask", scheduler_address=peer.address)
    finally:
        peer.close()
    assert time.perf_counter() - t0 < 1.0 + 2.0 + 2.0           # the bound, the join margin, slack
    assert why in str(e.value) and "\n" not in str(e.value)


@needs_dask
def test_a_real_scheduler_still_connects_through_the_bounded_path():
    import gc

    from dask.distributed import Client, LocalCluster

    # the refused connections of the tests before leave dask Clients to be collected; one
    # finalised inside LocalCluster's loop start takes the loop's lock again and deadlocks
    # (seen under pytest-xdist: Client.__del__ -> LoopRunner.stop inside LoopRunner.start)
    gc.collect()
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster:
        client = engines._remote_client(Client, cluster.scheduler_address)
        try:
            assert client.submit(sum, [1, 2, 3]).result(timeout=30) == 6
        finally:
            client.close()


@needs_dask
def test_a_scheduler_without_workers_is_a_boundedone_line_error(monkeypatch):
    # a connected scheduler with no worker queued the members for ever (killed at 120 s)
    from dask.distributed import Client, LocalCluster

    monkeypatch.setattr(engines, "SCHEDULER_WORKERS_TIMEOUT_S", 2.0)
    with LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster:
        t0 = time.perf_counter()
        with pytest.raises(EngineError, match="no worker joined within 2 s"):
            engines._remote_client(Client, cluster.scheduler_address)
        assert time.perf_counter() - t0 < 2.0 + 5.0
