"""Mean normalised innovation of the closed loop, split into its parts against the truth.

Per seed of a scenario (default: the cruise, seeds 1..6) the closed loop runs once with probes
on the flight software's dwell update (read-only: they look at the navigator's inputs and
outputs and change nothing). For every dwell that reached the filter's update, with
u = innovation / sqrt(S):

    innovation = z = (z - z_true)        TOA estimator error (photon noise, template)
                   + c dt_model          uploaded timing model minus the true phase
                   + H e                 prior state error (navigation and direction states)
                   + remainder           geometry the linear row does not carry

- z_true: the noise-free measurement. For each event of the dwell, the simulator's own true
  SSB arrival (the photon generator's delay and the truth's phase: `sim.truth.instrument`) against the
  flight software's predicted phase of the same clock reading (the dwell's context, as the TOA
  chain folds it): theta_true = mean(predicted - true phase), z_true = c theta_true / F.
- c dt_model: the uploaded model's phase minus the true phase at the events' true SSB times.
- e: true minus estimated state at the mid-dwell snapshot the update uses; H the update's row.

Printed: per pulsar and pooled, the mean of u and of each part over sqrt(S), with standard
errors (std / sqrt(n)), and the TOA error over the estimator's own sigma; per seed the mean u.

    python benchmarks/innovation_bias.py [--json] [--seeds 6] [--first-seed 1] [--days D]
                                         [--scenario cruise_to_mars] [--rows FILE]
                                         [--estimator-trials N] [--bins DAY ...]
                                         [--set SECTION.KEY=VALUE] [--paired-rows FILE]

`--bins 0 10 20 40` adds the parts per time bin of mid-dwell day (`per_bin`). `--set` changes one
scenario value for the run (e.g. `--set truth.cr=1.2`: the truth's SRP scale equal to the
filter's a priori 1). `--paired-rows FILE` (rows of the same seeds written with `--rows`) adds
the per-dwell difference of u, TOA and prior parts, this run minus FILE (`paired`).
`--estimator-trials N` adds the TOA chain alone (`estimator_chain`), N dwells per pulsar; with
`--seeds 0` only that.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tomllib
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from flightnav.status import MeasCode
import sim.loop.closed_loop as cl  # noqa: E402
from ephemeris.constants import C_MPS, DAY_S  # noqa: E402
from ephemeris.offline import configure_astropy  # noqa: E402
from ephemeris.planets import default_de421  # noqa: E402
from ephemeris.pulsars import get_pulsar  # noqa: E402
from flightnav import barycentre as bc  # noqa: E402
from flightnav.dwell_frame import DwellFrame  # noqa: E402
from flightnav.navigator import Navigator  # noqa: E402
from flightnav.toa import PulseTemplate, ToaEstimator  # noqa: E402
from sim.analysis import toa_statistics as toa_sim  # noqa: E402
from sim.scenario import schema as scenario  # noqa: E402
from sim.truth.instrument import FocusingInstrument  # noqa: E402
from sim.truth.light_time import true_direction_at, true_ssb_delay_s  # noqa: E402
from sim.truth.photons import PhotonSource  # noqa: E402

PARTS = ("u", "toa", "model", "prior", "prior_nav", "prior_dir", "remainder")
BIN_PARTS = ("u", "toa", "model", "prior_nav", "prior_dir", "remainder")


class Probe:
    """Read-only hooks on one closed-loop run: the world, the photons, each dwell's context."""

    def __init__(self):
        self.world = None
        self.photons = None
        self.model = None
        self.ctx = None
        self.rows = []

    def install(self):
        probe = self
        saved = [(cl, "build_world", cl.build_world),
                 (PhotonSource, "__init__", PhotonSource.__init__),
                 (DwellFrame, "context", DwellFrame.context),
                 (ToaEstimator, "estimate_dwell", ToaEstimator.estimate_dwell),
                 (Navigator, "_update", Navigator._update)]
        build_world, ps_init, context, estimate, update = (s[2] for s in saved)

        def build_world_probe(truth):
            probe.world = build_world(truth)
            return probe.world

        def ps_init_probe(ps, *a, **k):
            ps_init(ps, *a, **k)
            probe.photons = ps

        def context_probe(frame, m, n_dir, distance_m, timing_model):
            probe.model = timing_model
            return context(frame, m, n_dir, distance_m, timing_model)

        def estimate_probe(est, clock_ns, ctx, result=None):
            probe.ctx = ctx
            return estimate(est, clock_ns, ctx, result)

        def update_probe(nav, i, res, sigma_model, t_mid, rec):
            x_mid = nav.frame.x_mid.copy()
            z, sigma_toa_m = float(res.z_m), float(res.sigma_m)
            code = update(nav, i, res, sigma_model, t_mid, rec)
            probe.rows.append(probe.dwell_row(nav, i, x_mid, z, sigma_toa_m, t_mid, rec, code))
            return code

        cl.build_world = build_world_probe
        PhotonSource.__init__ = ps_init_probe
        DwellFrame.context = context_probe
        ToaEstimator.estimate_dwell = estimate_probe
        Navigator._update = update_probe
        return saved

    @staticmethod
    def uninstall(saved):
        for owner, name, value in saved:
            setattr(owner, name, value)

    # ---- one dwell against the truth
    def dwell_row(self, nav, i, x_mid, z, sigma_toa_m, t_mid, rec, code):
        ctx, ps, w = self.ctx, self.photons, self.world
        name = ps.target
        ev = ps.events["clock_ns"]
        inside = (ev >= ctx.start_clock_ns) & (ev <= ctx.end_clock_ns)
        x_pred = bc.clock_to_tdb_offsets(ev[inside], ctx.start_clock_ns, ctx.clock_drift,
                                         ctx.rate_poly)
        ph_pred = ctx.predictor.fold(x_pred, np.empty_like(x_pred))
        t_ssb = self.true_ssb_epochs(name, ps.t_start, ps.t_rel[inside])
        truth = w.truths[name]
        _, ph_true = truth.phase(t_ssb)
        _, ph_model = self.model.phase(t_ssb)
        f_hz = ctx.predictor.frequency_ssb_hz
        theta = _wrap(ph_pred - ph_true)
        z_true = C_MPS * float(np.mean(theta)) / f_hz
        dt_model_m = C_MPS * float(np.mean(_wrap(ph_model - ph_true))) / f_hz
        e_nav, e_dir, H = self.prior_error(nav, i, name, x_mid, t_mid)
        he_nav = float(H[:9] @ e_nav)
        he_dir = float(H[9:] @ e_dir)
        innov = float(rec["meas_innov_m"])
        s_m = float(rec["meas_innov_sigma_m"])
        day = (float(t_mid.to_seconds()) - w.t0_s) / DAY_S
        return {"pulsar": name, "code": int(code), "day": day, "z_m": z, "innov_m": innov,
                "s_m": s_m,
                "r_m": float(rec["meas_r_sigma_m"]), "sigma_toa_m": sigma_toa_m,
                "z_true_m": z_true, "model_m": dt_model_m, "prior_nav_m": he_nav,
                "prior_dir_m": he_dir, "theta_spread_m": C_MPS * float(np.std(theta)) / f_hz,
                "n_events": int(np.count_nonzero(inside))}

    def true_ssb_epochs(self, name, t_start, x_rel):
        """The photon generator's own true SSB arrival of craft-TDB offsets x_rel."""
        w = self.world
        psr = w.true_geometry[name]
        ts = float(t_start.to_seconds()) + x_rel
        r, _ = w.trajectory.state(ts)
        sun = default_de421().posvel("sun", ts)[0]
        delay = true_ssb_delay_s(r, sun, true_direction_at(psr, ts), psr.distance_m)
        return t_start + (x_rel + delay)

    def prior_error(self, nav, i, name, x_mid, t_mid):
        """True minus estimated state at the snapshot: navigation part, the whole angle-state
        part (zero but pulsar i's), and the update's measurement row."""
        w = self.world
        t_s = np.array([float(t_mid.to_seconds())])
        r, v = w.trajectory.state(t_s)
        tau = (t_s - w.t0_s) - w.trajectory.tdb_minus_tau_s(t_s)
        truth = np.concatenate([np.ravel(r), np.ravel(v),
                                [C_MPS * float(w.clock.bias_s(tau)[0]),
                                 C_MPS * float(w.clock.drift(tau)[0]), w.srp_scale_true]])
        e_nav = truth - x_mid[:9]
        e_dir = np.zeros(x_mid.size - 9)
        d = nav.directions
        j = int(d.index[i])
        if j >= 0:
            n_true = np.ravel(true_direction_at(w.true_geometry[name], t_s))
            delta = n_true - d.n_hat[i]
            e_dir[j - 9] = float(delta @ d.e_ra[i]) - x_mid[j]
            e_dir[j - 8] = float(delta @ d.e_dec[i]) - x_mid[j + 1]
        return e_nav, e_dir, nav._H.copy()


def _wrap(d):
    return d - np.floor(d + 0.5)


def run_seed(scn, seed):
    probe = Probe()
    saved = probe.install()
    try:
        res = cl.simulate(scn.replace(scenario={"seed": int(seed)}))
    finally:
        Probe.uninstall(saved)
    for r in probe.rows:
        r["seed"] = int(seed)
    return probe.rows, res.summary


def parts(rows):
    """Per row: u and its parts, each over sqrt(S); toa_own = TOA error over the TOA sigma."""
    a = {k: np.array([r[k] for r in rows], dtype=float) for k in rows[0] if k != "pulsar"}
    s = a["s_m"]
    out = {"u": a["innov_m"] / s, "toa": (a["z_m"] - a["z_true_m"]) / s,
           "model": a["model_m"] / s, "prior_nav": a["prior_nav_m"] / s,
           "prior_dir": a["prior_dir_m"] / s}
    out["prior"] = out["prior_nav"] + out["prior_dir"]
    out["remainder"] = (a["z_true_m"] - a["model_m"] - a["prior_nav_m"] - a["prior_dir_m"]) / s
    out["toa_own"] = (a["z_m"] - a["z_true_m"]) / a["sigma_toa_m"]
    return out


def mean_se(x):
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    n = x.size
    if n < 2:
        return {"n": int(n), "mean": float(np.mean(x)) if n else float("nan"), "se": float("nan")}
    m, se = float(np.mean(x)), float(np.std(x, ddof=1) / math.sqrt(n))
    z = round(m / se, 2) if se > 0 else float("nan")       # identical values: no spread
    return {"n": int(n), "mean": round(m, 5), "se": round(se, 5), "z": z}


def report(rows, summaries):
    """Statistics over the accepted dwells (a gated innovation is a fit on the wrong peak, tens
    to hundreds of sigma: it is listed, not averaged). The prior part is correlated from dwell to
    dwell, so its standard error is also given from the spread of the per-seed means."""
    rows = [r for r in rows if np.isfinite(r["innov_m"]) and np.isfinite(r["s_m"])]
    gated = [r for r in rows if r["code"] != MeasCode.ACCEPTED]
    rows = [r for r in rows if r["code"] == MeasCode.ACCEPTED]
    out = {"n_innovations": len(rows) + len(gated), "n_accepted": len(rows),
           "gated": [{"seed": r["seed"], "pulsar": r["pulsar"],
                      "u": round(r["innov_m"] / r["s_m"], 2)} for r in gated]}
    p = parts(rows)
    seeds = np.array([r["seed"] for r in rows])
    names = np.array([r["pulsar"] for r in rows])
    out["pooled"] = _group(p, np.ones(len(rows), dtype=bool), seeds)
    out["per_pulsar"] = {}
    for name in sorted(set(names.tolist())):
        sel = names == name
        out["per_pulsar"][name] = _group(p, sel, seeds)
        out["per_pulsar"][name]["median_sigma_toa_km"] = round(float(np.median(
            [r["sigma_toa_m"] for r in rows if r["pulsar"] == name])) / 1e3, 3)
    out["per_seed"] = {str(s): {"u": mean_se(p["u"][seeds == s]),
                                "toa": mean_se(p["toa"][seeds == s])}
                       for s in sorted(set(seeds.tolist()))}
    out["summaries"] = {str(k): {m: v.get(m) for m in ("pos_err_rms_km", "nis_mean", "nees_mean",
                                                        "measurements_accepted")}
                        for k, v in summaries.items()}
    return out


def report_bins(rows, edges_day):
    """Pooled and per pulsar, the accepted dwells of each time bin [edge_k, edge_k+1) of
    mid-dwell day (rows written before the day was recorded have none: refused by name)."""
    if any("day" not in r for r in rows):
        raise KeyError("rows: no 'day' field (written by an older innovation_bias.py); "
                       "--bins needs rows from this version")
    rows = [r for r in rows if r["code"] == MeasCode.ACCEPTED and np.isfinite(r["innov_m"])
            and np.isfinite(r["s_m"])]
    p = parts(rows)
    day = np.array([r["day"] for r in rows])
    seeds = np.array([r["seed"] for r in rows])
    names = np.array([r["pulsar"] for r in rows])
    out = {}
    for lo, hi in zip(edges_day[:-1], edges_day[1:]):
        in_bin = (day >= lo) & (day < hi)
        if not np.any(in_bin):
            continue
        b = {"pooled": _group(p, in_bin, seeds, BIN_PARTS)}
        for name in sorted(set(names[in_bin].tolist())):
            b[name] = _group(p, in_bin & (names == name), seeds, BIN_PARTS)
        out[f"{lo:g}-{hi:g}"] = b
    return out


def _group(p, sel, seeds, keys=None):
    """Each part's mean over the selected dwells; u and the prior part (both correlated from
    dwell to dwell within a run) also from the spread of the per-seed means."""
    g = {k: mean_se(p[k][sel]) for k in (keys or p)}
    g["u_between_seeds"] = _between_seeds(p["u"], sel, seeds)
    g["prior_between_seeds"] = _between_seeds(p["prior"], sel, seeds)
    return g


def _between_seeds(x, sel, seeds):
    """Mean and standard error from the per-seed means (the parts correlated within a run)."""
    return mean_se([float(np.mean(x[sel & (seeds == s)])) for s in sorted(set(seeds[sel]))])


def report_paired(rows, base_rows, edges_day):
    """Mean per-dwell difference of u, TOA and prior parts (rows minus base_rows) per time bin,
    pooled and per pulsar, over the dwells accepted in both (matched by seed, pulsar and
    mid-dwell day to 0.01 d). With the same seeds the photon and noise draws are largely shared,
    so the difference isolates what the changed setting does; its standard error is from the
    spread of the per-seed mean differences."""
    a, b = _by_dwell(rows), _by_dwell(base_rows)
    keys = sorted(set(a) & set(b))
    if not keys:
        raise ValueError("--paired-rows: no dwell matches (other seeds or scenario?)")
    pa, pb = parts([a[k] for k in keys]), parts([b[k] for k in keys])
    diff = {k: pa[k] - pb[k] for k in ("u", "toa", "prior")}
    seeds = np.array([k[0] for k in keys])
    names = np.array([k[1] for k in keys])
    day = np.array([a[k]["day"] for k in keys])
    out = {"matched": len(keys), "unmatched": len(a) + len(b) - 2 * len(keys)}
    for lo, hi in zip(edges_day[:-1], edges_day[1:]):
        in_bin = (day >= lo) & (day < hi)
        b_out = {}
        for name in ["pooled"] + sorted(set(names[in_bin].tolist())):
            sel = in_bin & ((names == name) if name != "pooled" else True)
            b_out[name] = {k: _between_seeds(v, sel, seeds) for k, v in diff.items()}
        out[f"{lo:g}-{hi:g}"] = b_out
    return out


def _by_dwell(rows):
    return {(r["seed"], r["pulsar"], round(r["day"], 2)): r for r in rows
            if r["code"] == MeasCode.ACCEPTED and np.isfinite(r["innov_m"])
            and np.isfinite(r["s_m"])}


def with_settings(scn, settings):
    """The scenario with each SECTION.KEY=VALUE (VALUE in TOML syntax) applied."""
    for item in settings:
        key, sep, value = item.partition("=")
        section, dot, name = key.strip().partition(".")
        if not sep or not dot:
            raise ValueError(f"--set {item!r}: expected SECTION.KEY=VALUE")
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
        scn = scn.replace(**{section: {name: parsed}})
    return scn


def estimator_chain(names, n_trials, seed=11, tobs_s=2000.0, scale=25.0):
    """The TOA chain alone at the cruise's counts per dwell, without the filter: a static craft,
    flight context = truth (same model, position, clock), events from the fake instrument
    (`sim.analysis.toa_statistics._EventsRunner`), flux and background x `scale` in `tobs_s` (the counts of a
    5e4 s dwell in 2000 s). z / sigma is the estimator's normalised error; |u| > 5 (a fit on the
    wrong peak, gated in flight) are counted and left out of the mean."""
    rng = np.random.default_rng(seed)
    out = {}
    for name in names:
        psr = get_pulsar(name)
        p = dict(toa_sim.pulsar_inputs(psr, "table1"))
        p["flux_ph_cm2_s"] *= scale
        inst = FocusingInstrument()
        inst.detector_bkg_counts_s_cm2 *= scale
        inst.cxb_ph_cm2_s_deg2 *= scale
        est = ToaEstimator(PulseTemplate.from_profile(psr.profile, n=4096), max_events=100_000)
        run = toa_sim._EventsRunner(psr, inst, p, tobs_s, est)
        u, n_ev = [], []
        for _ in range(n_trials):
            res, _, _ = run.trial(rng)
            if res.ok:
                u.append(res.z_m / res.sigma_m)
                n_ev.append(res.n_events)
        u = np.array(u)
        good = np.abs(u) < 5.0
        out[name] = {"trials": n_trials, "ok": int(u.size), "wrong_peak": int(np.sum(~good)),
                     "events_per_dwell": round(float(np.mean(n_ev)), 1) if n_ev else None,
                     "u": mean_se(u[good]), "std_u": round(float(np.std(u[good])), 4)}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--seeds", type=int, default=6, help="number of seeds (default 6)")
    ap.add_argument("--first-seed", type=int, default=1, help="first seed (default 1)")
    ap.add_argument("--scenario", default="cruise_to_mars")
    ap.add_argument("--days", type=float, default=None)
    ap.add_argument("--rows", default=None, help="also write every dwell's row (JSON) here")
    ap.add_argument("--from-rows", nargs="+", default=None,
                    help="no runs: the report of rows written before with --rows")
    ap.add_argument("--bins", type=float, nargs="+", default=None, metavar="DAY",
                    help="also per time bin: edges in days from the start (e.g. 0 10 20 40)")
    ap.add_argument("--paired-rows", default=None, metavar="FILE",
                    help="also the per-dwell difference (this run minus FILE's rows, matched by "
                         "seed, pulsar and day): the same seeds with one setting changed")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="change one scenario value for this run (TOML syntax), e.g. truth.cr=1.2")
    ap.add_argument("--estimator-trials", type=int, default=0,
                    help="also the TOA chain alone: this many dwells per pulsar (default 0)")
    a = ap.parse_args(argv)
    configure_astropy()
    scn = scenario.load(a.scenario)
    if a.days is not None:
        scn = scn.replace(scenario={"days": a.days})
    scn = with_settings(scn, a.set)
    rows, summaries = [], {}
    for f in a.from_rows or ():
        rows += json.loads(Path(f).read_text())
    for seed in ([] if a.from_rows else range(a.first_seed, a.first_seed + a.seeds)):
        r, s = run_seed(scn, seed)
        rows += r
        summaries[seed] = s
        print(f"seed {seed}: {len(r)} dwells", file=sys.stderr, flush=True)
    if a.rows:
        Path(a.rows).write_text(json.dumps(rows))
    out = report(rows, summaries) if rows else {}
    if rows and a.bins:
        out["per_bin"] = report_bins(rows, a.bins)
    if rows and a.paired_rows:
        out["paired"] = report_paired(rows, json.loads(Path(a.paired_rows).read_text()),
                                      a.bins or [0.0, math.inf])
    if a.estimator_trials > 0:
        out["estimator_chain"] = estimator_chain(list(scn.schedule.pulsars), a.estimator_trials)
    if a.json:
        print(json.dumps(out))
    else:
        print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
