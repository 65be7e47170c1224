"""Rerun recordings of runs (reads results; the loop never imports this).

:func:`load` reads a recording's signals back as numpy arrays;
:mod:`fuzzy_foaic.viz.recording` writes recordings and finds the viewer.
"""

from .read import load

__all__ = ["load"]
