"""Figures and the HTML report of a calibration (matplotlib imported lazily)."""
