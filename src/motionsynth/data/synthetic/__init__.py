"""The built-in synthetic motion library (see docs/synthetic.md)."""

from motionsynth.data.synthetic.library import (
    SyntheticSpec,
    generate,
    load_synthetic,
    load_synthetic_spec,
    parse_spec,
    write_synthetic_tree,
)

__all__ = ["SyntheticSpec", "generate", "load_synthetic", "load_synthetic_spec", "parse_spec", "write_synthetic_tree"]
