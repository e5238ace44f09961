"""The README's "Python API" example runs as written.

The one ```python block under the "## Python API" heading of README.md is extracted and executed
in a fresh namespace (3 days of the small `short_consistency` scenario). This checks the
documentation against the code: the names it uses exist and do what the text says. The figures
it prints are not compared with anything independent (other tests do that); the checks below
only make sure the run produced what the example claims to read.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def readme_api_example() -> str:
    text = README.read_text(encoding="utf-8")
    section = text.split("\n## Python API\n", 1)
    assert len(section) == 2, "README.md has no '## Python API' section"
    body = section[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", body, flags=re.S)
    assert len(blocks) == 1, f"expected one python block under Python API, got {len(blocks)}"
    return blocks[0]


def test_readme_python_api_example_runs(capsys):
    code = readme_api_example()
    assert len(code.splitlines()) <= 25
    namespace: dict = {"__name__": "readme_example"}
    exec(compile(code, "README.md (Python API)", "exec"), namespace)
    res = namespace["res"]
    out = capsys.readouterr().out
    assert f"{res.summary['cycles']} cycles" in out
    assert res.summary["days"] == 3.0 and res.summary["seed"] == 7
    # 3 days of 2000 s cycles, one record per cycle, 1 sigma and error finite
    assert len(res.records) == res.summary["cycles"] == int(3 * 86400 // 2000)
    assert np.all(np.isfinite(namespace["sigma_km"])) and np.all(np.isfinite(namespace["error_km"]))
    # what the example prints side by side, the 1 sigma and the error, must agree: truth (the
    # simulated world's trajectory) minus estimate inside 5 sigma on each axis. (Three days are
    # too short to show a wrong-signed measurement row here: tests/test_toa_estimator.py and
    # tests/test_measurement_guard_row.py check the row's sign against the geometry.)
    assert np.all(np.abs(namespace["error_km"]) < 5.0 * namespace["sigma_km"])
