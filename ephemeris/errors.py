"""The project's one exception tree (here because ephemeris is the lowest package: flightnav,
sim and hil_stub all import it).

    XnavError                          every exception class of the project derives from it
    +-- InputError (ValueError)        a file, key, flag or value the user handed us is unusable
    |   +-- InputFileMissing (FileNotFoundError)   ... a file the user named does not exist
    |   +-- InputKeyError (KeyError)               ... a name the user gave is not a known one
    +-- DataError                      the installed data products: missing, invalid, or asked
    |   |                              for an epoch outside their span
    |   +-- DataMissing (FileNotFoundError)        ... a data file is not installed
    +-- SolveError                     a numerical design or solve found no solution
    +-- RunError (RuntimeError)        a run under way failed: a process or link died, members
                                       of an ensemble failed

The `xnav` command shows an `InputError` or a `DataError` as one line and exits 2: the message
says what and where, and the fix is the user's (the file, the flag, the installation). Any other
exception is a fault of the program and keeps its traceback.

The second, standard base keeps every caller that catches ValueError, FileNotFoundError,
KeyError or RuntimeError working as before the tree existed (argparse, for one, turns a
ValueError from a `type=` function into a usage message). `DataError` and `SolveError` carry no
standard base of their own because their members were of different kinds (a missing kernel was
a FileNotFoundError, an epoch out of range a ValueError, a failed cruise design a
RuntimeError); each member keeps its old base next to the branch.

Flight code reports faults at run time as status values, never by raising; its exceptions are
raised only while it is being configured or loaded.
"""

from __future__ import annotations


class XnavError(Exception):
    """The base of every exception the project defines; never raised itself."""


class InputError(XnavError, ValueError):
    """Raised when a file, key, flag or value the user handed us cannot be used (a scenario, a
    .par file, a recording, a command-line flag, a load document); the message names the file,
    key or flag and why."""


class InputFileMissing(InputError, FileNotFoundError):
    """Raised when a file the user named (on the command line or in a scenario) does not exist."""


class InputKeyError(InputError, KeyError):
    """Raised when a name the user gave (a pulsar, an option's choice) is not a known one; also a
    KeyError for callers that look names up."""

    __str__ = Exception.__str__      # the message itself, not KeyError's repr() of it


class DataError(XnavError):
    """Raised when an installed data product (the DE421 kernel, the onboard ephemeris, the
    shipped catalogue) is missing or invalid, or is asked for an epoch outside its span."""


class DataMissing(DataError, FileNotFoundError):
    """Raised when a data file the project needs is not installed (the message says how to get
    it)."""


class SolveError(XnavError):
    """Raised when a numerical design or solve (Lambert's problem, the cruise design) finds no
    solution for the geometry it was given."""


class RunError(XnavError, RuntimeError):
    """Raised when a run under way fails: a hardware-in-the-loop process or link dies, or members
    of an ensemble fail."""
