"""Command-line interface; imported by nothing else in the package."""
