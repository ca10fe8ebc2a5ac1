"""Every entry point ``motionsynth`` exports carries a docstring example, and each one runs."""

import doctest
import tempfile

import pytest

import motionsynth

ENTRY_POINTS = ["load", "load_many", "save", "prepare", "PrepareOptions", "save_prepared", "load_prepared", "Config",
                "train", "resume", "Synthesizer", "evaluate_run", "compare", "reproduce"]  # fmt: skip


def test_every_entry_point_is_covered():
    assert set(ENTRY_POINTS) == set(motionsynth._LAZY) | {"load", "load_many", "save"}


def run_examples(name: str) -> None:
    entry = getattr(motionsynth, name)
    examples = [t for t in doctest.DocTestFinder(recurse=isinstance(entry, type)).find(entry, name) if t.examples]
    assert examples, f"motionsynth.{name} has no docstring example"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for example in examples:
        runner.run(example)
    assert runner.summarize(verbose=False).failed == 0, f"an example of motionsynth.{name} failed (printed above)"


# reproduce's example is the very call tests/test_reproduce.py's smoke fixture makes (a minute and
# a half), whose test checks the output the example shows: run here with -m slow only
SLOW_EXAMPLES = {"reproduce"}


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_EXAMPLES else n for n in ENTRY_POINTS]
)
def test_the_example_runs(name, monkeypatch, tmp_path):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # the examples' temporary folders go with the test's
    run_examples(name)
