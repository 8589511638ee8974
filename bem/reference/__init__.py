"""Closed-form reference solutions (Hertz contact and its subsurface stresses)."""
