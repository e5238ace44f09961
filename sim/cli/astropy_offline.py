"""astropy switched offline (`ephemeris.offline.configure_astropy`) right after its first import,
whoever imports it, instead of importing it (~0.3 s: astropy.utils.iers pulls astropy.table) in
every `xnav` command: the default `xnav run` never needs astropy (its epochs' text comes from
ERFA, `sim.formats.iso_epochs`)."""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys

from ephemeris.offline import configure_astropy


class _ConfigureAfterImport(importlib.abc.MetaPathFinder):
    """Finds `astropy` as the other finders do, and has its loader configure it once the package
    has run (before the module that imported it goes on)."""

    def find_spec(self, name, path=None, target=None):
        if name != "astropy":
            return None
        sys.meta_path.remove(self)                 # once: the real finders from here on
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        exec_module = spec.loader.exec_module

        def exec_then_configure(module):
            exec_module(module)
            configure_astropy()

        spec.loader.exec_module = exec_then_configure
        return spec


def configure_astropy_at_import() -> None:
    """Configure astropy now if it is imported, else at its first import (idempotent)."""
    if "astropy" in sys.modules:
        configure_astropy()
    elif not any(isinstance(f, _ConfigureAfterImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _ConfigureAfterImport())
