"""Record and replay files: everything the flight software received, in FITS.

Why FITS: it is the open format X-ray astronomy already keeps photon event lists in (OGIP event
files), astropy reads and writes it with no new dependency, and any FITS viewer (fv, ds9, TOPCAT,
astropy) can inspect a recording. Integers are stored as 64-bit and floats as IEEE doubles, so the
round trip is exact, which bit-for-bit replay needs.

Layout (one file):
    PRIMARY   header: XNAVREC format version, scenario name, seed, number of cycles
    CONFIG    one row, column JSON: the navigator's construction (configuration, pulsar list,
              initial state and covariance, start epoch) as JSON (floats written with repr, exact)
    EVENTS    one row per photon event offered to the navigator: CYCLE (the cycle whose delivery
              held it), CLOCK_NS, ENERGY_KEV, FLAGS (the driver -> navigator event record)
    UPLINKS   one row per uplinked item: CYCLE, TYPE (timing_model | glitch | command), JSON
              (the item; timing models as their par-file text)
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from flightnav.interfaces import EVENT_DTYPE
from flightnav.load import LoadError, decode_uplink, encode_uplink
from sim.loop.record_checks import RecordingError, check_recording, checked_model_from_text

FORMAT_VERSION = 2   # 2: every HDU carries FITS DATASUM/CHECKSUM, checked on load
TABLES = ("PRIMARY", "CONFIG", "EVENTS", "UPLINKS")


class Recorder:
    """Collects what the flight software receives during a run, then writes one FITS file.

    Parameters
    ----------
    model_to_text : callable
        Timing model -> text (par file) for the UPLINKS table.
    """

    def __init__(self, model_to_text):
        self.model_to_text = model_to_text
        self.meta: dict = {}
        self.config: dict = {}
        self._event_chunks: list[np.ndarray] = []
        self._event_cycles: list[np.ndarray] = []
        self.uplinks: list[tuple[int, str, str]] = []

    def set_config(self, config: dict, **meta) -> None:
        self.config = config
        self.meta.update(meta)

    def add_events(self, cycle: int, events: np.ndarray) -> None:
        self._event_chunks.append(np.array(events, dtype=EVENT_DTYPE, copy=True))
        self._event_cycles.append(np.full(len(events), cycle, dtype=np.int64))

    def add_uplink(self, cycle: int, item) -> None:
        kind, text = encode_uplink(item, self.model_to_text)
        self.uplinks.append((int(cycle), kind, text))

    def save(self, path) -> None:
        # lazy: astropy.io.fits ~0.28 s at import; only recordings need it
        from astropy.io import fits

        events = (np.concatenate(self._event_chunks) if self._event_chunks
                  else np.zeros(0, dtype=EVENT_DTYPE))
        cycles = (np.concatenate(self._event_cycles) if self._event_cycles
                  else np.zeros(0, dtype=np.int64))
        primary = fits.PrimaryHDU()
        h = primary.header
        h["XNAVREC"] = (FORMAT_VERSION, "xnav record/replay format version")
        h["SCENARIO"] = (str(self.meta.get("scenario", "")), "scenario name")
        h["SEED"] = (int(self.meta.get("seed", 0)), "scenario seed")
        h["NCYCLE"] = (int(self.meta.get("n_cycles", 0)), "navigator cycles run")
        h["COMMENT"] = "Everything the flight software received: config, photon events, uplinks."

        cfg_text = json.dumps({"meta": self.meta, "config": self.config})
        config_hdu = fits.BinTableHDU.from_columns(
            [fits.Column(name="JSON", format=f"{max(1, len(cfg_text))}A",
                         array=np.array([cfg_text]))], name="CONFIG")
        ev_hdu = fits.BinTableHDU.from_columns([
            fits.Column(name="CYCLE", format="K", array=cycles),
            fits.Column(name="CLOCK_NS", format="K", unit="ns", array=events["clock_ns"]),
            fits.Column(name="ENERGY_KEV", format="E", unit="keV", array=events["energy_kev"]),
            fits.Column(name="FLAGS", format="B", array=events["flags"]),
        ], name="EVENTS")
        width = max([1] + [len(t) for _, _, t in self.uplinks])
        up_hdu = fits.BinTableHDU.from_columns([
            fits.Column(name="CYCLE", format="K",
                        array=np.array([c for c, _, _ in self.uplinks], dtype=np.int64)),
            fits.Column(name="TYPE", format="16A",
                        array=np.array([k for _, k, _ in self.uplinks], dtype="U16")),
            fits.Column(name="JSON", format=f"{width}A",
                        array=np.array([t for _, _, t in self.uplinks], dtype=f"U{width}")),
        ], name="UPLINKS")
        fits.HDUList([primary, config_hdu, ev_hdu, up_hdu]).writeto(path, overwrite=True,
                                                                    checksum=True)


class Recording:
    """A loaded recording: `meta`, `config`, `event_cycles`, `events`, `uplinks` [(cycle, item)]."""

    def __init__(self, meta, config, event_cycles, events, uplinks):
        self.meta = meta
        self.config = config
        self.event_cycles = event_cycles
        self.events = events
        self.uplinks = uplinks

    def uplinks_by_cycle(self) -> dict[int, list]:
        out: dict[int, list] = {}
        for cycle, item in self.uplinks:
            out.setdefault(cycle, []).append(item)
        return out


def load_recording(path, model_from_text, check_contents: bool = True) -> Recording:
    """Read a recording (see `_load_recording`); astropy's warnings on a damaged file are
    silenced: the checksum check then says what is wrong in one line."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return _load_recording(path, model_from_text, check_contents)


def _load_recording(path, model_from_text, check_contents: bool = True) -> Recording:
    """Read a recording written by `Recorder.save`.

    Checksums are always checked; `check_contents` (the default) also validates the load
    document, uplinks and events as a replay needs them (`sim.loop.record_checks`); False only for
    tests of the file format itself with stand-in contents.

    Raises
    ------
    RecordingError
        Not a FITS file, not an xnav recording, a version this code does not read, a table whose
        FITS checksum does not match (named), or contents out of range (see `check_recording`).
    """
    from astropy.io import fits  # lazy: astropy.io.fits ~0.28 s at import; only recordings need it

    p = Path(path)
    if len(str(path)) > 4096 or not p.is_file():
        raise RecordingError(f"{str(path)[:200]}: not a regular file (missing, a directory, FIFO "
                             f"or device, or a path over 4096 characters)")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            hdul = fits.open(path, memmap=False, lazy_load_hdus=False)
    except Exception as exc:  # astropy raises OSError, ValueError, TypeError... on a bad file
        raise RecordingError(f"{path}: not a readable FITS file: {type(exc).__name__}: "
                             f"{str(exc).splitlines()[0] if str(exc) else ''}") from None
    with hdul:
        _check_sums(path, hdul)
        version = hdul[0].header.get("XNAVREC")
        if version is None:
            raise RecordingError(f"{path}: not an xnav recording (no XNAVREC keyword)")
        if version != FORMAT_VERSION:
            raise RecordingError(f"{path}: recording format {version}, this code reads "
                                 f"{FORMAT_VERSION}")
        try:
            doc = json.loads(hdul["CONFIG"].data["JSON"][0])
            if not (isinstance(doc, dict) and isinstance(doc.get("meta"), dict)
                    and isinstance(doc.get("config"), dict)):
                raise RecordingError(f"{path}: CONFIG: JSON must be an object with the objects "
                                     f"meta and config")
            _check_formats(path, hdul)
            ev = hdul["EVENTS"].data
            events = np.zeros(len(ev), dtype=EVENT_DTYPE)
            events["clock_ns"] = ev["CLOCK_NS"]
            events["energy_kev"] = ev["ENERGY_KEV"]
            events["flags"] = ev["FLAGS"]
            cycles = np.array(ev["CYCLE"], dtype=np.int64)
            up = hdul["UPLINKS"].data
            uplinks = [(int(c), decode_uplink(str(k), str(t), checked_model_from_text(
                model_from_text, f"{path}: UPLINKS row {i}") if check_contents
                else model_from_text))
                for i, (c, k, t) in enumerate(zip(up["CYCLE"], up["TYPE"], up["JSON"]))]
        except KeyError as exc:
            raise RecordingError(f"{path}: missing table or column {exc}") from None
        except (ValueError, TypeError, IndexError, ArithmeticError) as exc:
            if isinstance(exc, RecordingError):
                raise
            raise RecordingError(f"{path}: unreadable contents: {type(exc).__name__}: "
                                 f"{exc}") from None
        except LoadError as exc:
            raise RecordingError(f"{path}: UPLINKS: {exc}") from None
    rec = Recording(doc["meta"], doc["config"], cycles, events, uplinks)
    if check_contents:
        check_recording(rec, str(path))
    return rec


# the FITS types `Recorder.save` writes: a column of another type (1.5 in CYCLE, 300 in FLAGS)
# would be cast into the flight record silently, so it is refused instead
COLUMN_FORMATS = {"EVENTS": {"CYCLE": "K", "CLOCK_NS": "K", "ENERGY_KEV": "E", "FLAGS": "B"},
                  "UPLINKS": {"CYCLE": "K"}}


def _check_formats(path, hdul) -> None:
    for table, formats in COLUMN_FORMATS.items():
        columns = hdul[table].columns
        for name, fmt in formats.items():
            if name in columns.names and columns[name].format != fmt:
                raise RecordingError(f"{path}: table {table}: column {name} is FITS type "
                                     f"{columns[name].format}, a recording writes {fmt}")


def _check_sums(path, hdul) -> None:
    """Each table's FITS DATASUM and CHECKSUM (written by `Recorder.save`) must match."""
    if len(hdul) != len(TABLES):
        cut = "; a recording cut short loses its last tables" if len(hdul) < len(TABLES) else ""
        raise RecordingError(f"{path}: {len(hdul)} HDUs, an xnav recording has {len(TABLES)} "
                             f"({', '.join(TABLES)}){cut}")
    for name, hdu in zip(TABLES, hdul):
        if "CHECKSUM" not in hdu.header or "DATASUM" not in hdu.header:
            raise RecordingError(f"{path}: table {name}: no CHECKSUM/DATASUM keywords "
                                 f"(written before format 2, or stripped)")
        _check_whole(path, name, hdu)
        try:
            ok = hdu.verify_datasum() == 1 and hdu.verify_checksum() == 1
        except (ValueError, OSError, TypeError) as exc:  # astropy on data it cannot read
            raise RecordingError(f"{path}: table {name}: data unreadable, the recording is "
                                 f"truncated or corrupted ({type(exc).__name__})") from None
        if not ok:
            raise RecordingError(f"{path}: table {name}: FITS checksum mismatch, the recording "
                                 f"is corrupted")


def _check_whole(path, name, hdu) -> None:
    """The table's data, as its header declares it (FITS 4.0 sec. 3.3.2: NAXIS1 x NAXIS2 +
    PCOUNT bytes, padded to 2880-byte blocks), lies inside the file: a recording cut by whole
    blocks is named here, not left to astropy's reshape error."""
    size = Path(path).stat().st_size
    info = hdu.fileinfo()
    if info is None:
        return
    start, span = int(info["datLoc"]), int(info["datSpan"])
    if start + span > size:
        raise RecordingError(f"{path}: table {name}: truncated, its header declares "
                             f"{span} bytes of data from byte {start}, the file ends at byte "
                             f"{size} (the recording is cut)")
