"""Helpers shared by the tests (imported as a module; conftest.py holds only fixtures)."""

ARMS = ("rr", "rrr", "6r")
"""The study's arms, by CLI name."""
