"""The snapshot solver's chi-square gates: for d >= 1 measurement degrees of freedom the
gate_probability quantile of chi-square(d), and no gate (infinite) for d = 0.

Truth: scipy.stats.chi2.ppf (independent implementation), to 1e-9 relative (the flight's own
quantile agrees with scipy to ~5e-11). A table off by one (no gate at d = 1) would accept any
candidate of a 4-pulsar, 3-unknown solve.
"""

import math

import pytest
from scipy.stats import chi2

from flightnav.snapshot import SnapshotSolver


@pytest.mark.parametrize("p", [0.9999, 0.997])
def test_measurement_gates_are_chi_square_quantiles_per_degree_of_freedom(p):
    solver = SnapshotSolver(max_pulsars=6, gate_probability=p, chunk=16)
    table = solver._chi2_meas
    assert len(table) == 7 and math.isinf(table[0])
    for d in range(1, 7):
        assert table[d] == pytest.approx(chi2.ppf(p, d), rel=1e-9)
    for k in (3, 4):
        assert solver._chi2_prior[k] == pytest.approx(chi2.ppf(p, k), rel=1e-9)
