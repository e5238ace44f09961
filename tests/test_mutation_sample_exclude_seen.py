"""benchmarks/mutation.py's --exclude-seen: a fresh sample never holds a mutant a recorded run saw.

Truth: set arithmetic on a made-up record (names, not mutmut's output): the sample is drawn
from the package's mutants less every name a recorded run gave a result, has the size asked and
is reproducible from the seed.
"""

import json

from benchmarks import mutation


def test_the_sample_avoids_every_recorded_mutant(tmp_path, monkeypatch):
    names = [f"ephemeris.parfile.x_f__mutmut_{i}" for i in range(1, 41)]
    seen = set(names[:25])
    record = {"runs": [{"label": "old", "packages": {"ephemeris": {
        "status": {n: "killed" for n in sorted(seen)}, "described": {}}}}]}
    path = tmp_path / "record.json"
    path.write_text(json.dumps(record))
    monkeypatch.setattr(mutation, "RECORD", path)
    results = {"ephemeris": {n: 1 for n in names}}
    exclude, labels = mutation.seen_mutants(results, ["ephemeris"])
    assert labels == ["old"] and exclude["ephemeris"] == seen
    chosen = mutation.choose(results, ["ephemeris"], None, 10, 5, exclude)
    assert len(chosen) == 10 and not chosen & seen
    assert chosen == mutation.choose(results, ["ephemeris"], None, 10, 5, exclude)
    # asked for more than are left: every unseen one, once
    assert mutation.choose(results, ["ephemeris"], None, 99, 5, exclude) == set(names) - seen
