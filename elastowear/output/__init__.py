"""Outputs of a run: files written atomically, VTK, plots."""
