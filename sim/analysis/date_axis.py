"""Calendar dates (UTC) on a plot's time axis: matplotlib dates from the runs' UTC ISO strings
(timeline.csv's `t_utc`, astropy's offline leap-second table), with the days since the start on
a secondary axis so that both read."""

from __future__ import annotations

from datetime import datetime

import numpy as np


def utc_datetimes(iso) -> list[datetime]:
    """datetime (naive, UTC) of each ISO 8601 string ('2026-11-03T13:11:56.110')."""
    return [datetime.fromisoformat(str(s)) for s in iso]


def dates_on_axis(ax, t_days=None, t0=None) -> None:
    """Format `ax`'s x axis (plotted against `utc_datetimes`) with calendar dates; with
    `t_days` and `t0` (the datetime of day 0) a top axis in days since the start too."""
    import matplotlib.dates as mdates  # lazy: with pyplot (sim.analysis.plots.agg_pyplot)

    loc = mdates.AutoDateLocator(minticks=3, maxticks=8)
    ax.xaxis.set_major_locator(loc)
    ax.xaxis.set_major_formatter(mdates.ConciseDateFormatter(loc))
    ax.set_xlabel("date (UTC)")
    if t_days is not None and t0 is not None:
        base = mdates.date2num(t0)
        top = ax.secondary_xaxis("top", functions=(lambda x: x - base, lambda d: d + base))
        top.set_xlabel("days since start")


def as_datetime64(dates):
    """Naive datetimes as a datetime64[us] array: what matplotlib's `date2num` turns them into
    first (the plotted numbers are the same), once per run instead of once per figure, and
    cheap to hand to the figure worker. Other input (aware datetimes, datetime64) is returned
    as an array unchanged."""
    d = np.asarray(dates)
    if (np.issubdtype(d.dtype, np.datetime64) or not d.size
            or getattr(d.flat[0], "tzinfo", None) is not None):
        return d
    return d.astype("datetime64[us]")


def utc_of_days(t_days, t0_iso: str) -> np.ndarray:
    """Datetimes of `t_days` after the UTC ISO epoch `t0_iso` (a UTC day is 86400 s away from
    leap seconds; within a run the 1 s steps of one do not show on a plot)."""
    from datetime import timedelta

    t0 = datetime.fromisoformat(t0_iso)
    return np.array([t0 + timedelta(days=float(d)) for d in np.asarray(t_days)])
