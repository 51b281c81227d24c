"""Offline evaluation: reconstruct a recording, score it, compare methods (SPEC §7)."""
