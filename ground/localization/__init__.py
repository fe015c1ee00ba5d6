"""Localization: a detected person's pad-frame position (paper eqs. 1-2), and its evaluation.

``locate`` is what the live pipeline runs (numpy only); ``evaluate`` scores positions against a
ground-truth trajectory and plots them; ``eval_cli`` is ``panodock eval localization``.
"""
