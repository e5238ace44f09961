"""`xnav` run in process (`sim.cli.main(argv)`), its output captured, under a SIGALRM timeout:
the command classes that would cost a 2-4 s interpreter start per input in a subprocess
(phases, template, compare, run --truth-oem).

Outcome of one call before the class's own oracle (as `cli.run_case` judges a subprocess):
- hang: past the timeout; traceback: an exception out of `main` (the CLI lets every non-user
  error through with its traceback), or an exit status other than 0 or 2;
- clear_error: exit 2 with the last stderr line `xnav CMD: error: ...` naming one of `names`
  (the file or flag the input changed; argparse's own `xnav CMD: error:` usage line too);
  exit 2 without such a line is a traceback (the user is not told what is wrong);
- exit 0: None, the class's oracle decides.
"""

from __future__ import annotations

import contextlib
import io
import logging
import signal


class Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise Timeout()


def run_xnav(argv, timeout_s: float):
    """(exit status or None, stdout, stderr, exception or None) of `xnav argv` in process."""
    from sim.cli import main

    out, err = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout_s)
    # logging's last-resort handler writes to the sys.stderr of the moment: the captured one
    handler = logging.lastResort
    logging.lastResort = logging.StreamHandler(err)
    logging.lastResort.setLevel(logging.WARNING)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(list(argv))
        exc = None
    except SystemExit as e:                       # argparse: exit 2 after its usage line
        rc, exc = (e.code if isinstance(e.code, int) else 1), None
    except BaseException as e:  # noqa: BLE001 -- a traceback the CLI would show, or Timeout
        rc, exc = None, e
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
        logging.lastResort = handler
    return rc, out.getvalue(), err.getvalue(), exc


def judge_exit(rc, stderr: str, exc, names=(), timeout_s: float = 0.0):
    """(class, why) for a call that did not succeed, None for exit 0 (see module)."""
    if isinstance(exc, Timeout):
        return "hang", f"no answer in {timeout_s:g} s"
    if exc is not None:
        return "traceback", f"{type(exc).__name__}: {str(exc)[:240]}"
    lines = stderr.strip().splitlines()
    last = lines[-1] if lines else ""
    if rc == 0:
        return None
    if rc != 2:
        return "traceback", f"exit {rc}: {last[:200]}"
    if not (last.startswith("xnav ") and ": error: " in last):
        return "traceback", f"exit 2 without an error line: {last[:200]}"
    if names and not any(str(n) in last for n in names):
        return "traceback", f"refusal not naming {', '.join(map(str, names))}: {last[:200]}"
    return "clear_error", ""
