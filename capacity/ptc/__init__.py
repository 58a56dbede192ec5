"""Predictive braking enforcement algorithm (TTCI PBEA v3.3)."""
