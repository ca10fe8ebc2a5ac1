"""``motionsynth evaluate``: the motion and standard metrics of one run's generator."""

from __future__ import annotations

from pathlib import Path

from motionsynth.core.errors import DataError
from motionsynth.data.prepare import PrepareOptions, load_prepared, prepare
from motionsynth.evaluation.recogniser import evaluator_of
from motionsynth.generation import Synthesizer
from motionsynth.training.run import prepared_path
from motionsynth.workflows.reproduce.metrics import evaluate_generator
from motionsynth.workflows.reproduce.presets import PRESETS


def evaluate_run(
    run: str | Path,
    *,
    data: str | Path | None = None,
    label: str = "action",
    step: int | None = None,
    repetitions: int = 20,
    progress: bool = True,
) -> dict:
    """Seeds and real motions: the test split of ``data`` (a prepared folder; default the run's
    own), or of a motion library folder prepared with 20 % of its subjects held out. The
    recognition evaluator is trained once on the train split and cached, so two calls on the
    same data measure with the same network. Data without both splits are refused: a
    recogniser trained on the windows it evaluates would flatter every generator.

    Example:
        >>> import tempfile, motionsynth
        >>> folder = tempfile.mkdtemp()
        >>> motions = motionsynth.load_many("synthetic:subjects=4,seed=0")
        >>> data = motionsynth.prepare(motions, motionsynth.PrepareOptions(test_fraction=0.25), progress=False)
        >>> prepared = motionsynth.save_prepared(data, f"{folder}/prepared")
        >>> config = motionsynth.Config.from_toml("smoke", ["train.iterations=2"])  # tiny: seconds on a CPU
        >>> run = motionsynth.train(config, prepared, f"{folder}/runs", progress=False)
        >>> result = motionsynth.evaluate_run(run, repetitions=2, progress=False)
        >>> standard = result["standard"]
        >>> standard["fid_over_floor"] > 0, 0 <= standard["accuracy"]["mean"] <= 1
        (True, True)
    """
    from motionsynth.data.synthetic.library import cache_dir

    run = Path(run)
    synthesizer = Synthesizer.from_run(run, step=step)
    path = Path(data) if data is not None else prepared_path(run)
    if (path / "manifest.json").is_file():
        windows = load_prepared(path)
    else:
        from motionsynth.data.library import read_library

        motions = read_library(path, progress=progress).motions
        if not motions:
            raise DataError(f"--data {path}: neither a prepared folder nor a library with readable motions")
        windows = prepare(motions, PrepareOptions(test_fraction=0.2, seed=0), source=str(path), progress=progress)
    if label not in windows.labels:
        raise DataError(f"--label {label}: {path} has labels {', '.join(windows.labels)}")
    test, train = windows.select("test"), windows.select("train")
    if test.size == 0 or train.size == 0:
        missing = "held-out (test)" if test.size == 0 else "training"
        raise DataError(
            f"{path} holds no {missing} windows: evaluation needs held-out subjects to generate from and training "
            "subjects for the recognition network; give --data with both (a prepared folder with a test split, "
            "or a library folder, of which 20 % of the subjects are then held out)"
        )
    prior = synthesizer.config.model.prior
    evaluator = evaluator_of(windows, train, test, label, prior, PRESETS["fast"].classifier, cache_dir())
    result = evaluate_generator(synthesizer, windows, test, evaluator, label, repetitions)
    return {"run": str(run), "step": synthesizer.step, "data": str(path), "label": label, **result}
