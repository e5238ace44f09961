"""`python -m ephemeris.build_onboard --help` says what each option does.

The expectation is what the two options do: --output names the product file written,
--survey measures the candidate layouts without writing one. argparse prints the help and exits with status 0.
"""

import pytest

from ephemeris import build_onboard


def test_help_describes_both_options(capsys):
    with pytest.raises(SystemExit) as done:
        build_onboard.main(["--help"])
    assert done.value.code == 0
    out = " ".join(capsys.readouterr().out.split())      # argparse wraps lines
    assert "--output OUTPUT product file to write" in out
    assert "--survey measure candidate layouts against DE421 and print them (no file)" in out
