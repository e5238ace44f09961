"""`checked_covariance`: each defect alone is refused by name, a good matrix comes back unchanged.

Reference: the module docstring ("refuses, by name, a matrix that is not 3x3, not finite, not
symmetric or not positive semi-definite, and a q that is negative or not finite") and the
function's messages. Each case spoils one property of an otherwise good upload.
"""

import numpy as np
import pytest

from flightnav.upload_covariance import CovarianceError, SYMMETRY_RTOL, checked_covariance

GOOD = np.array([[4e-6, 1e-12, 0.0],
                 [1e-12, 1e-15, 1e-22],
                 [0.0, 1e-22, 1e-27]])


def _good():
    return GOOD.copy()


@pytest.mark.parametrize("cov, words", [
    ([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], "must be 3x3"),                       # 2 rows
    ([[1.0, 0.0, 0.0], [0.0, 1.0], [0.0, 0.0, 1.0]], "must be 3x3"),           # one short row
    ([["a", 0, 0], [0, 1, 0], [0, 0, 1]], "not a numeric matrix"),
    (np.eye(2), "got shape (2, 2)"),
    (np.eye(4), "got shape (4, 4)"),
])
def test_wrong_size_or_type_is_refused(cov, words):
    with pytest.raises(CovarianceError, match=words.replace("(", r"\(").replace(")", r"\)")):
        checked_covariance(cov)


@pytest.mark.parametrize("i, j", [(0, 0), (1, 2), (2, 1)])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_one_non_finite_element_is_refused(i, j, bad):
    c = _good()
    c[i, j] = bad
    with pytest.raises(CovarianceError, match="non-finite element"):
        checked_covariance(c)


@pytest.mark.parametrize("i", [0, 1, 2])
def test_one_negative_variance_is_refused(i):
    c = _good()
    c[i, i] = -c[i, i] if c[i, i] else -1e-30
    with pytest.raises(CovarianceError, match="negative variance"):
        checked_covariance(c)


def test_asymmetry_beyond_the_tolerance_is_refused_and_within_it_accepted():
    # |C01 - C10| against SYMMETRY_RTOL sqrt(C00 C11) (the documented tolerance)
    scale = np.sqrt(GOOD[0, 0] * GOOD[1, 1])
    c = _good()
    c[0, 1] += 10 * SYMMETRY_RTOL * scale
    with pytest.raises(CovarianceError, match="not symmetric"):
        checked_covariance(c)
    c = _good()
    c[0, 1] += 0.1 * SYMMETRY_RTOL * scale
    out, _ = checked_covariance(c)
    assert out.tobytes() == c.tobytes()


def test_not_positive_semi_definite_is_refused():
    # correlation 1.5 between phase and dF0: the 2x2 block has eigenvalues 1 +- 1.5 in
    # correlation units (hand derivation), one negative
    c = _good()
    c[0, 1] = c[1, 0] = 1.5 * np.sqrt(GOOD[0, 0] * GOOD[1, 1])
    with pytest.raises(CovarianceError, match="not positive semi-definite"):
        checked_covariance(c)


@pytest.mark.parametrize("q, words", [("x", "not a number"), (None, "not a number"),
                                      (-1e-30, "finite and >= 0"), (np.nan, "finite and >= 0"),
                                      (np.inf, "finite and >= 0")])
def test_bad_red_noise_q_alone_is_refused(q, words):
    with pytest.raises(CovarianceError, match=words):
        checked_covariance(_good(), q)


@pytest.mark.parametrize("q", [0.0, 1e-30, 2])
def test_good_upload_comes_back_unchanged(q):
    c, qq = checked_covariance(_good().tolist(), q)
    assert c.dtype == np.float64 and c.tobytes() == GOOD.tobytes() and qq == float(q)


def test_a_zero_variance_row_is_accepted():
    # a parameter the fit held fixed: zero row and column, PSD (documented: semi-definite)
    c = _good()
    c[2, :] = c[:, 2] = 0.0
    out, _ = checked_covariance(c, where="u7")
    assert out.tobytes() == c.tobytes()


def test_where_names_the_upload_in_the_message():
    with pytest.raises(CovarianceError, match="^u7: covariance has a non-finite"):
        checked_covariance(np.full((3, 3), np.nan), where="u7")
