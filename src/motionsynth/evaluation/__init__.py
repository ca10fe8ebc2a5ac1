"""Metrics and protocols for judging generated motion."""
