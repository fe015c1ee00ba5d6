"""Scoring a detector: COCO AP all / near / far on plain and rotated test sets and recall at the
operating threshold (``evaluate``), and the figures (``plots``)."""
