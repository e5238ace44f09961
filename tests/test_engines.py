"""sim.loop.engines: the same members give the same bytes on every engine; failures are named by seed.

The reference in each comparison is the member function called directly in this process, one job
after another, with no engine in between (so an engine that reorders, drops, duplicates or alters
a member cannot pass); the cheap members are sim.loop.engines' test helpers because dask workers
import their functions by module and cannot import this test module.
"""

import time

import pytest

from sim.loop import engines, ensemble

from sim.scenario import schema as scenario
from sim.loop.engines import EngineError, EnsembleError, Job

TIMING_KEYS = ("wall_s", "cycle_cpu_us_p99")      # the only summary figures that are not seeded

needs_dask = pytest.mark.skipif(not engines.dask_available(), reason="dask.distributed absent")


def _seeded_part(result: dict) -> dict:
    """A closed-loop member's result without its own wall-clock and CPU timings."""
    summary = {k: v for k, v in result["summary"].items() if k not in TIMING_KEYS}
    return {**result, "summary": summary}


def _demo_jobs(seeds, n=2000):
    return [Job((s, n), s, 1.5) for s in seeds]


@pytest.fixture(scope="module")
def closed_loop_direct():
    """Two 2-day short_consistency members, called directly (the reference)."""
    scn = scenario.load("short_consistency").replace(scenario={"days": 2.0})
    jobs = engines.ensemble_jobs(scn, [2, 3])
    direct = [ensemble._ensemble_member(j.payload) for j in jobs]
    return jobs, [engines.canonical_bytes(_seeded_part(r)) for r in direct]


@pytest.mark.parametrize("engine", ["serial", "process",
                                    pytest.param("dask", marks=[needs_dask, pytest.mark.slow])])
def test_closed_loop_members_identical_on_every_engine(engine, closed_loop_direct):
    """Real closed-loop members (2 seeds, 2 days): NEES, NIS, innovations and the seeded summary
    figures are byte-identical to the direct in-process calls, in seed order."""
    jobs, want = closed_loop_direct
    got = engines.map_members(ensemble._ensemble_member, jobs, engine=engine, workers=2)
    assert [r["summary"]["seed"] for r in got] == [2, 3]
    assert [engines.canonical_bytes(_seeded_part(r)) for r in got] == want
    assert want[0] != want[1]                     # the seeds do differ: the check can fail


def test_canonical_bytes_sees_a_one_ulp_change():
    """canonical_bytes (the comparison above) distinguishes values one ulp apart."""
    import numpy as np

    a = {"x": np.array([1.0, 2.0]), "s": {"v": 0.1}}
    b = {"x": np.array([1.0, np.nextafter(2.0, 3.0)]), "s": {"v": 0.1}}
    c = {"x": np.array([1.0, 2.0]), "s": {"v": np.nextafter(0.1, 1.0)}}
    assert engines.canonical_bytes(a) == engines.canonical_bytes({"s": {"v": 0.1},
                                                                  "x": np.array([1.0, 2.0])})
    assert engines.canonical_bytes(a) != engines.canonical_bytes(b)
    assert engines.canonical_bytes(a) != engines.canonical_bytes(c)


def test_job_order_and_progress_by_members_and_days():
    """Process pool, 5 demo members on 2 workers: results in job order equal the direct calls;
    progress counts every member once, days grow to the jobs' total, partial reports in between."""
    jobs = _demo_jobs([9, 4, 7, 1, 5])
    calls = []
    got = engines.map_members(engines.demo_member, jobs, engine="process", workers=2,
                              progress=lambda *a: calls.append(a))
    want = [engines.demo_member(j.payload) for j in jobs]
    assert [engines.canonical_bytes(r) for r in got] == [engines.canonical_bytes(r) for r in want]
    done = [c[0] for c in calls]
    days = [c[2] for c in calls]
    assert done == sorted(done) and done[-1] == 5 and sorted(set(done)) == [0, 1, 2, 3, 4, 5]
    assert all(c[1] == 5 and c[3] == pytest.approx(7.5) for c in calls)
    assert days == sorted(days) and days[-1] == pytest.approx(7.5)
    # demo_member reports half-way: some updates carry a running member's half (0.75 days)
    assert any(abs(d / 1.5 - round(d / 1.5)) > 0.1 for d in days)


@pytest.mark.parametrize("engine", ["process", pytest.param("dask", marks=needs_dask)])
def test_worker_death_retried_then_reported_by_seed(engine):
    """Seed 13 ends its worker process (os._exit) on every attempt: after the retry it is named
    in EnsembleError; the other members' results are kept and correct; the survivors' half-way
    reports arrived as partial progress (days at an odd multiple of 0.75)."""
    jobs = _demo_jobs([12, 13, 14])
    calls = []
    with pytest.raises(EnsembleError, match=r"seeds 13\)") as info:
        engines.map_members(engines.dying_member, jobs, engine=engine, workers=2, retries=1,
                            progress=lambda *a: calls.append(a))
    assert calls[-1][:2] == (3, 3) and calls[-1][2] == pytest.approx(4.5)
    assert any(abs(c[2] / 1.5 - round(c[2] / 1.5)) > 0.1 for c in calls)
    assert list(info.value.failed) == [13]
    assert "attempt 2" in info.value.failed[13]           # retried once, then reported
    kept = info.value.results
    assert kept[1] is None
    assert engines.canonical_bytes(kept[0]) == engines.canonical_bytes(
        engines.demo_member((12, 2000)))
    assert engines.canonical_bytes(kept[2]) == engines.canonical_bytes(
        engines.demo_member((14, 2000)))


def test_worker_death_once_is_recovered_by_the_retry(tmp_path):
    """A member whose first attempt kills its worker succeeds on the second: no error, its result
    equals the direct call's."""
    jobs = [Job((5, 100, str(tmp_path / "m5")), 5, 1.0), Job((6, 100, str(tmp_path / "m6")), 6, 1.0)]
    got = engines.map_members(engines.flaky_member, jobs, engine="process", workers=2)
    assert (tmp_path / "m5").exists() and (tmp_path / "m6").exists()   # both first attempts died
    assert [engines.canonical_bytes(r) for r in got] == [
        engines.canonical_bytes(engines.demo_member((s, 100))) for s in (5, 6)]
    with pytest.raises(EnsembleError, match="seeds 7"):
        engines.map_members(engines.flaky_member, [Job((7, 100, str(tmp_path / "m7")), 7, 1.0)],
                            engine="process", retries=0)


@pytest.mark.parametrize("engine", ["serial", "process"])
def test_member_exception_reported_by_seed(engine):
    """A member that raises (negative sample count) is named by seed with its exception."""
    jobs = [Job((1, 10), 1, 1.0), Job((2, -1), 2, 1.0)]
    with pytest.raises(EnsembleError, match=r"seeds 2\).*ValueError") as info:
        engines.map_members(engines.demo_member, jobs, engine=engine, workers=2)
    assert list(info.value.failed) == [2] and info.value.results[0]["seed"] == 1


@needs_dask
@pytest.mark.slow  # waits out the 10 s connect timeout: CI runs it, the fast tier does not
def test_unreachable_scheduler_is_a_bounded_one_line_error():
    """Nothing listens on port 1: a one-line EngineError naming the address within ~10 s."""
    t0 = time.perf_counter()
    with pytest.raises(EngineError, match=r"tcp://127\.0\.0\.1:1: not reachable within 10 s") as e:
        engines.map_members(engines.demo_member, _demo_jobs([1]), engine="dask",
                            scheduler_address="tcp://127.0.0.1:1")
    assert time.perf_counter() - t0 < 20.0
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("kwargs,match", [
    ({"jobs": []}, "zero seeds"),
    ({"engine": "spark"}, "engine 'spark'"),
    ({"workers": 0}, "workers must be >= 1"),
    ({"retries": -1}, "retries must be >= 0"),
    ({"engine": "process", "scheduler_address": "tcp://h:8786"}, "needs engine 'dask'"),
])
def test_bad_arguments_are_clear_errors(kwargs, match):
    args = {"jobs": _demo_jobs([1]), **kwargs}
    with pytest.raises(EngineError, match=match):
        engines.map_members(engines.demo_member, **args)


def test_dask_missing_names_the_extra(monkeypatch):
    monkeypatch.setattr(engines, "dask_available", lambda: False)
    with pytest.raises(EngineError, match=r"pip install 'xnav\[dask\]'"):
        engines.map_members(engines.demo_member, _demo_jobs([1]), engine="dask")


def test_default_pool_size_is_the_machine_cores():
    import os

    assert engines.default_workers() == os.cpu_count()
