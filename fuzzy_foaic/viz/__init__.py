"""Rerun recordings of runs (reads results; the loop never imports this)."""
