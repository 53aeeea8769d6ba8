"""Baseline planners: fixed footsteps (eq. 13) and the exact bilinear NLP (eq. 12)."""
