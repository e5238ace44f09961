"""`templates_from_doc`'s guards, each bad template alone, beside good templates.

Reference: its docstring and LoadError messages: the optional ``templates`` table must be a
table, name only pulsars of the document, and hold for each ">= 8 finite samples with a
positive mean"; without the table there are no templates.
"""

import math

import numpy as np
import pytest

from flightnav.load import LoadError, templates_from_doc

GOOD = [1.0, 2.0, 3.0, 4.0, 3.0, 2.0, 1.0, 0.5]


def _doc(templates):
    return {"pulsars": ["B1937+21", "B0531+21"], "templates": templates}


@pytest.mark.parametrize("samples", [GOOD[:7], [GOOD, GOOD], GOOD[:7] + [math.nan],
                                     GOOD + [math.inf], [0.0] * 8, [-1.0] * 8,
                                     [1.0] * 7 + [-8.0], ["a"] * 8, None, "12345678"])
def test_each_bad_sample_set_alone_is_refused(samples):
    with pytest.raises(LoadError, match="templates.B0531\\+21: need a list of >= 8 finite"):
        templates_from_doc(_doc({"B1937+21": GOOD, "B0531+21": samples}))


def test_a_template_of_another_pulsar_and_a_table_that_is_not_one_are_refused():
    with pytest.raises(LoadError, match="templates.J0437-4715: not one of the document's"):
        templates_from_doc(_doc({"J0437-4715": GOOD}))
    with pytest.raises(LoadError, match="templates must be a table, got list"):
        templates_from_doc(_doc([GOOD]))


def test_good_templates_come_back_as_float_arrays():
    out = templates_from_doc(_doc({"B1937+21": GOOD, "B0531+21": [1] * 8}))
    assert set(out) == {"B1937+21", "B0531+21"}
    assert out["B1937+21"].dtype == np.float64 and out["B1937+21"].tolist() == GOOD
    assert templates_from_doc({"pulsars": ["B1937+21"]}) == {}
