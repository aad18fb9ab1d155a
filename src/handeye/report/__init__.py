"""Figures (SVG, written directly) and the HTML report of a calibration."""
