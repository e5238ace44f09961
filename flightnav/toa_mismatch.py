"""Template-mismatch test of a dwell's TOA fit (part of the TOA chain, `flightnav.toa`).

After the phase fit, the dwell's events are folded into B equal phase bins and compared with the
fitted model, bin b expecting E_b = (N / B) [(1 - a) + a F_b(theta)] counts, F_b the mean of the
template shifted by the fitted phase theta over the bin (exact for the tabulated template:
`PulseTemplate.bin_means`), a the fitted pulsed share. Pearson's statistic
X^2 = sum_b (O_b - E_b)^2 / E_b is compared with the chi-square quantile of the stated
false-alarm probability for B - 3 degrees of freedom (B bins, the total fixed, theta and a
fitted). A dwell above it is refused (`ToaStatus.TEMPLATE_MISMATCH`): its pulse is not the
template's (a drifting timing model smears it, a wrong template misplaces it), so its Fisher
sigma does not describe its error.

Bins: B starts at `max_bins` (64) and adjacent pairs are merged (64 -> 32 -> 16 -> 8) until every
expected count is at least `MIN_EXPECTED` = 5 (the usual rule for Pearson's chi-square); a dwell
for which 8 bins still do not reach it is not tested (`mismatch_bins` 0 in the result).

Flight code: the thresholds are computed once at construction (`flightnav.chi2`, `math` only);
`passes` never raises, works on arrays of at most `max_bins` plus the dwell's points (at most the
fine-histogram size or the unbinned limit of the estimator) and costs O(points + B).
"""

from __future__ import annotations

import numpy as np

from flightnav import chi2

MISMATCH_BINS = 64
MISMATCH_FALSE_ALARM = 1e-3
MIN_BINS = 8
MIN_EXPECTED = 5.0
FITTED_PARAMETERS = 2            # theta and the pulsed share a


class MismatchTest:
    """Chi-square of the folded counts against the fitted template model."""

    def __init__(self, template, max_bins: int = MISMATCH_BINS,
                 false_alarm: float = MISMATCH_FALSE_ALARM, n_fine_bins: int = 16384):
        self.template = template
        self.max_bins = int(max_bins)
        self.false_alarm = float(false_alarm)
        self.thresholds = {}
        if self.max_bins == 0:
            return
        b = self.max_bins
        if b < MIN_BINS or b & (b - 1) or n_fine_bins % b:
            raise ValueError(f"template-mismatch bins {b}: need 0 (off) or a power of two "
                             f">= {MIN_BINS} dividing the fine histogram ({n_fine_bins} bins)")
        if not 0.0 < self.false_alarm < 1.0:
            raise ValueError(f"template-mismatch false-alarm probability {false_alarm}: "
                             "need 0 < p < 1")
        while b >= MIN_BINS:
            self.thresholds[b] = chi2.quantile(1.0 - self.false_alarm, b - 1 - FITTED_PARAMETERS)
            b //= 2

    @property
    def enabled(self) -> bool:
        return self.max_bins > 0

    def passes(self, ph, w, n: float, theta: float, alpha: float, res) -> bool:
        """Run the test on the dwell's phases `ph` (cycles, weights `w` or None; n counts in all)
        at the fitted (theta, alpha); fill `res.mismatch_*`; False when it is refused."""
        if not self.enabled:
            return True
        b = self.max_bins
        idx = ((ph - np.floor(ph)) * b).astype(np.int64)
        np.clip(idx, 0, b - 1, out=idx)
        observed = np.bincount(idx, weights=w, minlength=b).astype(np.float64)
        expected = (n / b) * ((1.0 - alpha) + alpha * self.template.bin_means(theta, b))
        while b > MIN_BINS and not np.min(expected) >= MIN_EXPECTED:
            observed = observed.reshape(-1, 2).sum(axis=1)
            expected = expected.reshape(-1, 2).sum(axis=1)
            b //= 2
        if not np.min(expected) >= MIN_EXPECTED:
            return True                        # too few counts for the test: not run
        d = observed - expected
        res.mismatch_chi2 = float(np.sum(d * d / expected))
        res.mismatch_bins = b
        res.mismatch_threshold = self.thresholds[b]
        return res.mismatch_chi2 <= res.mismatch_threshold

    def reason(self, res) -> str:
        return (f"template mismatch: chi-square {res.mismatch_chi2:.1f} for {res.mismatch_bins} "
                f"bins ({res.mismatch_bins - 1 - FITTED_PARAMETERS} dof) > "
                f"{res.mismatch_threshold:.1f} (false-alarm probability {self.false_alarm:.2g})")
