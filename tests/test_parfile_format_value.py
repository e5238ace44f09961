"""How an edited .par value is written: exactly, or refused naming what it was given.

Truth: Python's repr round trip of floats (float(repr(x)) == x, exact since Python 3.1), the
decimal text of ints and Decimals, and the rule that a .par field is a number or a word: a
bool, a non-finite float, a complex number or a list has no .par form and is refused by type.
"""

import math
from decimal import Decimal

import numpy as np
import pytest

from ephemeris.parfile import format_value


@pytest.mark.parametrize("x", [0.1, -1.728e-15, 173.6879458121843, 5e-324, np.float32(0.1)])
def test_floats_round_trip_exactly(x):
    assert float(format_value(x)) == float(x)


def test_ints_decimals_and_words_exactly():
    assert format_value(np.int64(-123456789012345)) == "-123456789012345"
    assert format_value(Decimal("55321.000000000000123")) == "55321.000000000000123"
    assert format_value("TT(BIPM2019)") == "TT(BIPM2019)"


@pytest.mark.parametrize(("value", "error", "words"), [
    (True, TypeError, "bool"), (math.inf, ValueError, "finite"), (1 + 2j, TypeError, "complex"),
    ([1.0], TypeError, "list")])
def test_values_without_a_par_form_are_refused_by_type(value, error, words):
    with pytest.raises(error) as err:
        format_value(value)
    assert words in str(err.value)
