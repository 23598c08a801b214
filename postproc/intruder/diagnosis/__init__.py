"""Mismatch diagnosis: a load-cell recording against the model (intruder-diagnose)."""
