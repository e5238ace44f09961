"""The per-segment part of `sim.truth.instrument.generate_dwell`: photons of every segment of a dwell.

`events_batched` (the default) draws each segment's random numbers in the same order as before
(the draws' sizes depend on earlier draws, so the stream cannot be taken in one piece) and does
all the arithmetic on the whole dwell at once: the inverse phase series, the Newton step, the
merge of source and background, proper time, clock reading and dead time. Each element sees the
same floating-point operations as in `events_per_segment` (the previous method, kept for the
benchmark's baseline and the equivalence test), so the events are the same bits; the cost per
1000 s segment falls from about 160 us of numpy call overhead to a few array calls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class SegmentGrid:
    """A dwell cut into n_seg segments of seg seconds (x = craft TDB since the dwell start)."""
    n_seg: int
    seg: float
    duration_s: float
    ph_edges: np.ndarray          # (n_seg + 1,) pulse phase since the dwell start at the edges
    base: float                   # fractional phase at the dwell start
    rate_src: float               # ph/s, pulsed
    rate_bkg: float               # ph/s, background and unpulsed
    icdf: object                  # within-pulse phase by inverse CDF (.draw(uniforms))
    inv_all: np.ndarray           # (n_seg, k) Chebyshev series x(phase) per segment
    fwd_all: np.ndarray           # (n_seg, k) phase(x) - p0 per segment
    dfwd_all: np.ndarray          # (n_seg, k - 1) its derivative
    dmt: np.ndarray               # (2 n_seg + 1,) D(x) - D(0), D = TDB - tau
    d_frac: float                 # fractional seconds of t_start - t0
    big: float                    # D(0)
    d_sec: int                    # whole seconds of t_start - t0
    clock: object                 # TrueClock (.bias_s)
    res_ns: int                   # time resolution
    dead_ns: int                  # dead time


def _clenshaw(x, coef):
    """numpy.polynomial.chebyshev.chebval's recursion, coefficients per element: coef (N, k)."""
    k = coef.shape[1]
    if k == 1:
        return coef[:, 0] + 0 * x
    if k == 2:
        return coef[:, 0] + coef[:, 1] * x
    x2 = 2 * x
    c0 = coef[:, -2]
    c1 = coef[:, -1]
    for i in range(3, k + 1):
        tmp = c0
        c0 = coef[:, -i] - c1
        c1 = tmp + c1 * x2
    return c0 + c1 * x


def _draws(rng, g: SegmentGrid):
    """Per segment, in the previous order: source count, pulse numbers, uniforms; background.

    23,000 segments a cruise, a quarter of them without a source photon: the empty draws,
    which take nothing from the stream, are skipped (numpy's `integers` costs ~7 us a call)."""
    counts_s, pulses, uniforms, counts_b, bkg_u = [], [], [], [], []
    poisson, integers, random = rng.poisson, rng.integers, rng.random
    src_rate_seg, bkg_lam = g.rate_src * g.seg, g.rate_bkg * g.seg
    base = g.base
    edges = g.ph_edges.tolist()
    for s in range(g.n_seg):
        p0, p1 = edges[s], edges[s + 1]
        k0 = math.floor(base + p0)
        k1 = math.floor(base + p1)
        n_cover = poisson(src_rate_seg * (k1 - k0 + 1) / (p1 - p0))
        if n_cover:
            pulses.append(integers(k0, k1 + 1, size=n_cover))
            uniforms.append(random(n_cover))
        counts_s.append(n_cover)
        n_bkg = poisson(bkg_lam)
        if n_bkg:
            bkg_u.append(random(n_bkg))
        counts_b.append(n_bkg)
    empty = [np.zeros(0)]
    return (np.concatenate(pulses or empty).astype(np.float64), np.concatenate(uniforms or empty),
            np.array(counts_s, dtype=np.int64), np.concatenate(bkg_u or empty),
            np.array(counts_b, dtype=np.int64))


def _source_x(g: SegmentGrid, pulse, uni, counts):
    """Source photons in time order: their segment index and craft TDB x."""
    seg_of = np.repeat(np.arange(g.n_seg), counts)
    p0 = g.ph_edges[:-1][seg_of]
    p1 = g.ph_edges[1:][seg_of]
    relph = pulse + g.icdf.draw(uni) - g.base
    inside = (relph >= p0) & (relph < p1)
    relph, seg_of, p0, p1 = relph[inside], seg_of[inside], p0[inside], p1[inside]
    # segments cover ordered, disjoint phase ranges: one sort = the per-segment sorts in a row
    order = np.argsort(relph, kind="stable")
    relph, seg_of, p0, p1 = relph[order], seg_of[order], p0[order], p1[order]
    xs = _clenshaw(2.0 * (relph - p0) / (p1 - p0) - 1.0, g.inv_all[seg_of])
    lo = seg_of * g.seg
    uu = (xs - lo) * (2.0 / g.seg) - 1.0
    xs -= (_clenshaw(uu, g.fwd_all[seg_of]) - (relph - p0)) / _clenshaw(uu, g.dfwd_all[seg_of])
    return seg_of, xs


def _merge(g: SegmentGrid, seg_s, xs, bkg_u, counts_b):
    """Source and background of each segment merged in time (background after equal times)."""
    seg_b = np.repeat(np.arange(g.n_seg), counts_b)
    lo_b = seg_b * g.seg
    xb = lo_b + g.seg * bkg_u
    counts_s = np.bincount(seg_s, minlength=g.n_seg)
    start_s = np.concatenate([[0], np.cumsum(counts_s)])
    start_b = np.concatenate([[0], np.cumsum(counts_b)])
    # segment s lies in [lo, lo + seg], s + 1 from lo + seg on: one sort = the per-segment sorts
    xb.sort()
    if not np.count_nonzero(xs[1:] < xs[:-1]):
        # xs sorted across the segments: a segment's rank is the dwell's, less the photons
        # before the segment, clipped to the segment (the same counts as per segment)
        rank = np.searchsorted(xs, xb, side="right") - start_s[seg_b]
        np.clip(rank, 0, counts_s[seg_b], out=rank)
    else:
        rank = np.empty(xb.size, dtype=np.int64)
        for s in np.flatnonzero(counts_b):
            a, b = start_b[s], start_b[s + 1]
            rank[a:b] = np.searchsorted(xs[start_s[s]:start_s[s + 1]], xb[a:b], side="right")
    pos_b = (start_s[:-1] + start_b[:-1])[seg_b] + rank + (np.arange(xb.size) - start_b[seg_b])
    xm = np.empty(xs.size + xb.size)
    flag = np.ones(xm.size, dtype=bool)
    flag[pos_b] = False
    xm[pos_b] = xb
    xm[flag] = xs
    seg_m = np.repeat(np.arange(g.n_seg), counts_s + counts_b)
    return xm, flag, seg_m


def _clock_ns(g: SegmentGrid, xm, seg_m):
    lo_all = np.arange(g.n_seg) * g.seg
    hi_all = np.nextafter(np.minimum(lo_all + g.seg, g.duration_s), 0.0)   # elementwise
    lo = lo_all[seg_m]
    np.clip(xm, lo, hi_all[seg_m], out=xm)
    d0, d1, d2 = g.dmt[2 * seg_m], g.dmt[2 * seg_m + 1], g.dmt[2 * seg_m + 2]
    u = (xm - lo) * (2.0 / g.seg) - 1.0
    dm = d1 + 0.5 * (d2 - d0) * u + 0.5 * (d2 - 2.0 * d1 + d0) * u * u
    part = (g.d_frac - g.big) + xm - dm                  # (tau - tau0) - d_sec
    part += g.clock.bias_s(part + g.d_sec)
    part *= 1e9 / g.res_ns
    part += 0.5
    clk = np.floor(part).astype(np.int64)
    clk *= g.res_ns
    clk += np.int64(g.d_sec * 1_000_000_000)
    return clk


def _dead_time_keep(g: SegmentGrid, clk, seg_m):
    """Dead time as before: within a segment against the previous event, and a segment's first
    event against the last event kept before it."""
    keep = np.ones(clk.size, dtype=bool)
    first = np.ones(clk.size, dtype=bool)
    first[1:] = seg_m[1:] != seg_m[:-1]
    np.greater_equal(clk[1:] - clk[:-1], g.dead_ns, out=keep[1:])
    kept_inner = np.flatnonzero(keep & ~first)
    starts = np.flatnonzero(first)
    ends = np.append(starts[1:], clk.size)
    j = np.searchsorted(kept_inner, ends, side="left") - 1
    last_inner = np.where(j >= 0, kept_inner[np.maximum(j, 0)] if kept_inner.size else -1, -1)
    last_clock = None
    for a, li in zip(starts.tolist(), last_inner.tolist()):
        keep[a] = last_clock is None or int(clk[a]) - last_clock >= g.dead_ns
        if li > a:
            last_clock = int(clk[li])
        elif keep[a]:
            last_clock = int(clk[a])
    return keep


def events_batched(rng, g: SegmentGrid):
    """(x, is_source, clock_ns, n_dead) of the dwell, in time order."""
    pulse, uni, counts_s, bkg_u, counts_b = _draws(rng, g)
    seg_s, xs = _source_x(g, pulse, uni, counts_s)
    xm, flag, seg_m = _merge(g, seg_s, xs, bkg_u, counts_b)
    clk = _clock_ns(g, xm, seg_m)
    n_dead = 0
    if g.dead_ns > 0 and clk.size:
        keep = _dead_time_keep(g, clk, seg_m)
        n_dead = clk.size - int(np.count_nonzero(keep))
        if n_dead:
            clk, xm, flag = clk[keep], xm[keep], flag[keep]
    return xm, flag, clk, n_dead


def events_per_segment(rng, g: SegmentGrid):
    """The previous method, one segment after another (the benchmark's baseline): same result."""
    cheb_ns = np.polynomial.chebyshev
    seg, duration_s, base, icdf, dmt = g.seg, g.duration_s, g.base, g.icdf, g.dmt
    d_frac, big, d_sec, clock, res, dead_ns = g.d_frac, g.big, g.d_sec, g.clock, g.res_ns, g.dead_ns
    ns_whole = np.int64(d_sec * 1_000_000_000)
    x_parts, src_parts, clk_parts = [], [], []
    last_clock = None
    n_dead = 0
    for s in range(g.n_seg):
        p0, p1 = g.ph_edges[s], g.ph_edges[s + 1]
        lo = s * seg
        # Poisson process on the whole pulses covering [p0, p1), thinned to [p0, p1) (exact).
        k0 = math.floor(base + p0)
        k1 = math.floor(base + p1)
        n_cover = rng.poisson(g.rate_src * seg * (k1 - k0 + 1) / (p1 - p0))
        pulse = rng.integers(k0, k1 + 1, size=n_cover).astype(np.float64)
        relph = pulse + icdf.draw(rng.random(n_cover)) - base
        relph = np.sort(relph[(relph >= p0) & (relph < p1)])     # phase order = time order
        if relph.size:
            xs = cheb_ns.chebval(2.0 * (relph - p0) / (p1 - p0) - 1.0, g.inv_all[s])
            # one Newton step on the forward series squares the inverse series' small error
            uu = (xs - lo) * (2.0 / seg) - 1.0
            xs -= (cheb_ns.chebval(uu, g.fwd_all[s]) - (relph - p0)) / \
                cheb_ns.chebval(uu, g.dfwd_all[s])
        else:
            xs = relph
        xb = np.sort(lo + seg * rng.random(rng.poisson(g.rate_bkg * seg)))
        # merge two sorted arrays (background placed after equal source times)
        n_s, n_b = xs.size, xb.size
        pos_b = np.searchsorted(xs, xb, side="right") + np.arange(n_b)
        xm = np.empty(n_s + n_b)
        flag = np.ones(n_s + n_b, dtype=bool)
        flag[pos_b] = False
        xm[pos_b] = xb
        xm[flag] = xs
        np.clip(xm, lo, np.nextafter(min(lo + seg, duration_s), 0.0), out=xm)
        # D(x) - D(0) on this segment: quadratic through x_fine[2s], [2s+1], [2s+2]
        d0, d1, d2 = dmt[2 * s], dmt[2 * s + 1], dmt[2 * s + 2]
        u = (xm - lo) * (2.0 / seg) - 1.0
        dm = d1 + 0.5 * (d2 - d0) * u + 0.5 * (d2 - 2.0 * d1 + d0) * u * u
        part = (d_frac - big) + xm - dm                  # (tau - tau0) - d_sec
        part += clock.bias_s(part + d_sec)
        # round to the nearest tick (d_sec * 1e9 is a whole number of ticks: res divides 1 s)
        part *= 1e9 / res
        part += 0.5
        clk = np.floor(part).astype(np.int64)
        clk *= res
        clk += ns_whole
        if dead_ns > 0 and clk.size:
            keep = np.empty(clk.size, dtype=bool)
            keep[0] = last_clock is None or clk[0] - last_clock >= dead_ns
            np.greater_equal(clk[1:] - clk[:-1], dead_ns, out=keep[1:])
            nd = clk.size - int(np.count_nonzero(keep))
            if nd:
                n_dead += nd
                clk, xm, flag = clk[keep], xm[keep], flag[keep]
        if clk.size:
            last_clock = int(clk[-1])
        x_parts.append(xm)
        src_parts.append(flag)
        clk_parts.append(clk)
    return (np.concatenate(x_parts), np.concatenate(src_parts), np.concatenate(clk_parts),
            n_dead)
