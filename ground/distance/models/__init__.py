"""Trained distance models shipped with the package (XGBoost JSON + metadata sidecars)."""
