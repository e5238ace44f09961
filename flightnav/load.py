"""The flight load document and the uplink codec: what the ground hands the flight software.

The load document is JSON-able: ``{"config": ..., "x0": [...], "P0": [[...]], "pulsars": [...]}``,
optionally ``"templates": {pulsar: [samples]}`` (TOA templates earned on the ground; a pulsar
left out uses its catalogue profile).
``config`` mirrors `flightnav.config.NavigatorConfig` field by field (``t0`` as [sec, frac],
``cycle_s``, then one table per sub-config), written and read from the dataclasses themselves, so
a new configuration field needs no key list here. Reading refuses a key the dataclasses do not
have (`LoadError` naming it); a key left out takes the dataclass default.

Uplinks travel as (TYPE, JSON text); timing models as their par-file text (`model_to_text`,
`model_from_text`), with the ground fit's covariance and red-noise allowance when it sent them
(checked here: `flightnav.upload_covariance.checked_covariance`, a `LoadError` naming the defect). Nothing here reads a file: the host reads the catalogue and the onboard
ephemeris and passes them to `build_navigator`.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from ephemeris.errors import InputError
from ephemeris.timescales import MissionTime
from flightnav import config as fc
from flightnav.interfaces import Command, GlitchNotice, TimingModelUpload
from flightnav.model_codec import model_from_text, model_to_text  # noqa: F401 (codec's home)
from flightnav.navigator import Navigator
from flightnav.upload_covariance import CovarianceError, checked_covariance


class LoadError(InputError):
    """A load document or uplink that cannot be used: the message names the key and why."""


def time_to_json(t: MissionTime) -> list:
    """MissionTime -> [sec, frac] (exact through JSON)."""
    return [int(t.sec), float(t.frac)]


# |TDB seconds from J2000| of any epoch a document may name: +-10,000 years, far inside int64
MAX_ABS_EPOCH_S = 10_000 * 366 * 86_400


def time_from_json(v, where: str = "epoch") -> MissionTime:
    """[sec, frac] -> MissionTime; anything else (huge, non-integer seconds, a fraction outside
    [0, 1)) is a LoadError naming `where`, not an OverflowError."""
    ok = (isinstance(v, (list, tuple)) and len(v) == 2 and isinstance(v[0], int)
          and not isinstance(v[0], bool) and isinstance(v[1], (int, float))
          and abs(v[0]) <= MAX_ABS_EPOCH_S and 0.0 <= float(v[1]) < 1.0)
    if not ok:
        raise LoadError(f"load document: {where} = {str(v)[:80]} is not an epoch [seconds from "
                        f"J2000 within +-{MAX_ABS_EPOCH_S:.3g}, fraction in [0, 1)]")
    return MissionTime(np.int64(v[0]), float(v[1]))


# ---- configuration <-> document -----------------------------------------------------------------

def _to_json(v):
    if isinstance(v, MissionTime):
        return time_to_json(v)
    if dataclasses.is_dataclass(v):
        return {f.name: _to_json(getattr(v, f.name)) for f in dataclasses.fields(v)}
    return list(v) if isinstance(v, tuple) else v


def config_to_doc(cfg: fc.NavigatorConfig) -> dict:
    """The ``config`` table of a load document (every field of `NavigatorConfig`)."""
    return _to_json(cfg)


def _default(f):
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None


def _from_json(default, v, where: str):
    """`v` read as the type of the field's default (nested dataclasses table by table)."""
    if isinstance(default, MissionTime):
        return time_from_json(v, where)
    if dataclasses.is_dataclass(default):
        return _from_table(type(default), v, where)
    return tuple(v) if isinstance(default, tuple) else v


def _from_table(cls, table, where: str):
    if not isinstance(table, dict):
        raise LoadError(f"load document: {where} must be a table, got {type(table).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    values = {}
    for key, v in table.items():
        if key not in fields:
            raise LoadError(f"load document: unknown key {where}.{key}; known keys in {where}: "
                            f"{', '.join(fields)}")
        values[key] = _from_json(_default(fields[key]), v, f"{where}.{key}")
    return cls(**values)


def config_from_doc(table: dict) -> fc.NavigatorConfig:
    """`NavigatorConfig` from a document's ``config`` table; unknown keys raise `LoadError`."""
    return _from_table(fc.NavigatorConfig, table, "config")


def load_document(cfg: fc.NavigatorConfig, x0, P0, templates=None) -> dict:
    """The load document of a navigator configuration and its initial estimate; `templates`
    ({pulsar: samples of f at k/n}, optional) replaces those pulsars' TOA templates."""
    doc = {"config": config_to_doc(cfg), "x0": np.asarray(x0, dtype=np.float64).tolist(),
           "P0": np.asarray(P0, dtype=np.float64).tolist(),
           "pulsars": list(cfg.schedule.pulsars)}
    if templates:
        doc["templates"] = {name: np.asarray(s, dtype=np.float64).tolist()
                            for name, s in templates.items()}
    return doc


def templates_from_doc(doc: dict) -> dict:
    """{pulsar: samples} of the document's optional ``templates`` table, checked."""
    table = doc.get("templates", {})
    if not isinstance(table, dict):
        raise LoadError(f"load document: templates must be a table, got {type(table).__name__}")
    out = {}
    for name, samples in table.items():
        if name not in doc["pulsars"]:
            raise LoadError(f"load document: templates.{name}: not one of the document's "
                            f"pulsars ({', '.join(doc['pulsars'])})")
        try:
            s = np.asarray(samples, dtype=np.float64)
        except (TypeError, ValueError):
            s = np.empty(0)
        if s.ndim != 1 or s.size < 8 or not np.all(np.isfinite(s)) or not np.mean(s) > 0:
            raise LoadError(f"load document: templates.{name}: need a list of >= 8 finite "
                            "samples with a positive mean")
        out[name] = s
    return out


def build_navigator(doc: dict, pulsars, ephemeris):
    """The navigator of a load document.

    Parameters
    ----------
    doc : dict
        The load document.
    pulsars : mapping name -> ephemeris.pulsars.Pulsar
        The catalogue (read by the host); the document's pulsars are taken from it, in order.
    ephemeris : ephemeris.onboard.OnboardEphemeris
    """
    unknown = sorted(set(doc) - {"config", "x0", "P0", "pulsars", "templates"})
    if unknown:
        raise LoadError(f"load document: unknown key {unknown[0]}")
    missing = [n for n in doc["pulsars"] if n not in pulsars]
    if missing:
        raise LoadError(f"load document: pulsars: {missing[0]!r} is not in the catalogue given")
    return Navigator(config_from_doc(doc["config"]), [pulsars[n] for n in doc["pulsars"]],
                     ephemeris, np.array(doc["x0"]), np.array(doc["P0"]),
                     templates=templates_from_doc(doc))


# ---- uplink codec -------------------------------------------------------------------------------

def encode_uplink(item, to_text=model_to_text) -> tuple[str, str]:
    """(TYPE, JSON text) of one uplinked item."""
    if isinstance(item, TimingModelUpload):
        doc = {"pulsar": item.pulsar, "model": to_text(item.model),
               "fit_epoch": time_to_json(item.fit_epoch),
               "valid_from": time_to_json(item.valid_from),
               "valid_until": time_to_json(item.valid_until)}
        if item.covariance is not None:     # floats through JSON repr: the same bits back
            doc.update(covariance=np.asarray(item.covariance, dtype=np.float64).tolist(),
                       red_noise_q=float(item.red_noise_q))
        return "timing_model", json.dumps(doc)
    if isinstance(item, GlitchNotice):
        return "glitch", json.dumps({"pulsar": item.pulsar, "epoch": time_to_json(item.epoch)})
    if isinstance(item, Command):
        doc = {"kind": int(item.kind), "pulsar": item.pulsar}
        if item.dv_mps:                  # a commanded manoeuvre
            doc.update(dv_mps=[float(v) for v in item.dv_mps], epoch_s=float(item.epoch_s))
        return "command", json.dumps(doc)
    raise TypeError(f"encode_uplink: cannot encode an uplink of type {type(item).__name__}")


def decode_uplink(kind: str, text: str, from_text=model_from_text):
    """The item of (TYPE, JSON text); `LoadError` for an unknown TYPE."""
    d = json.loads(text)
    if kind == "timing_model":
        return TimingModelUpload(pulsar=d["pulsar"], model=from_text(d["model"]),
                                 fit_epoch=time_from_json(d["fit_epoch"]),
                                 valid_from=time_from_json(d["valid_from"]),
                                 valid_until=time_from_json(d["valid_until"]),
                                 **_uplinked_covariance(d))
    if kind == "glitch":
        return GlitchNotice(pulsar=d["pulsar"], epoch=time_from_json(d["epoch"]))
    if kind == "command":
        return Command(kind=int(d["kind"]), pulsar=d["pulsar"],
                       dv_mps=tuple(d.get("dv_mps", ())), epoch_s=float(d.get("epoch_s", 0.0)))
    raise LoadError(f"unknown uplink type {kind!r} (timing_model, glitch, command)")


def _uplinked_covariance(d: dict) -> dict:
    """The covariance fields of a timing_model uplink, checked (`LoadError` naming the defect)."""
    unknown = sorted(set(d) - {"pulsar", "model", "fit_epoch", "valid_from", "valid_until",
                               "covariance", "red_noise_q"})
    if unknown:
        raise LoadError(f"timing_model uplink: unknown key {unknown[0]}")
    if "covariance" not in d:
        if "red_noise_q" in d:
            raise LoadError("timing_model uplink: red_noise_q given without a covariance")
        return {}
    try:
        cov, q = checked_covariance(d["covariance"], d.get("red_noise_q", 0.0),
                                    f"timing_model uplink ({d.get('pulsar')!r})")
    except CovarianceError as exc:
        raise LoadError(str(exc)) from None
    return {"covariance": cov, "red_noise_q": q}


def round_trip_upload(item):
    """The item as the flight software receives it after the codec (same bits live and replay)."""
    if isinstance(item, TimingModelUpload):
        return decode_uplink(*encode_uplink(item))
    return item
