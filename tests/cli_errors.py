"""What the CLI tests share: the real files they hand to `xnav`, and the check that a refusal is
one line on stderr with exit status 2 (never a traceback)."""

from __future__ import annotations

from pathlib import Path

from sim.cli import main

DATA = Path(__file__).parent / "data" / "real"
NICER = DATA / "J0218_nicer_2070030405_cleanfilt_cut_bary.evt"
J0218_PAR = DATA / "PSR_J0218+4232.par"


def one_line_error(capsys, argv) -> str:
    """Run `xnav argv`; assert exit 2 with one line on stderr and no traceback; the line."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    return err
