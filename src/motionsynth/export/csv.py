"""CSV export: one row per frame, one column per joint coordinate, with a header (the writer
lives with the reader in formats/csvtable.py, so the two cannot drift apart)."""

from motionsynth.formats.csvtable import format_csv, write_csv

__all__ = ["format_csv", "write_csv"]
