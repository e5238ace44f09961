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


def test_without_output_the_product_is_written_where_the_flight_loads_it(monkeypatch, capsys,
                                                                         tmp_path):
    # reference: every onboard-file refusal tells the user to run `python -m
    # ephemeris.build_onboard` (no option); that must rebuild the file OnboardEphemeris loads
    # (ephemeris.onboard.DEFAULT_PATH). The build itself is stood in for (minutes of DE421).
    from ephemeris import onboard

    written = []

    def fake_build(path):
        written.append(path)
        out = tmp_path / "stand_in.npz"
        out.write_bytes(b"x")
        return out

    monkeypatch.setattr(build_onboard, "build", fake_build)
    assert build_onboard.main([]) == 0
    assert written == [onboard.DEFAULT_PATH]
    assert build_onboard.main(["--output", str(tmp_path / "other.npz")]) == 0
    assert written[-1] == tmp_path / "other.npz"
    assert "wrote" in capsys.readouterr().out
