"""`sim.formats.deferred_writes`: writes queued in the block run in order when it ends, also
when it raised; outside a block they run at once."""

import pytest

from sim.formats.deferred_writes import deferrable, writes_deferred

done = []


@deferrable
def _write(name):
    done.append(name)
    return name


def test_writes_run_in_order_at_the_end_of_the_block():
    done.clear()
    assert _write("now") == "now" and done == ["now"]
    with writes_deferred():
        assert _write("a") is None
        with writes_deferred():
            _write("b")
        assert done == ["now"]
    assert done == ["now", "a", "b"]


def test_writes_queued_before_a_failure_are_written():
    done.clear()
    with pytest.raises(ValueError):
        with writes_deferred():
            _write("a")
            raise ValueError("x")
    assert done == ["a"]
