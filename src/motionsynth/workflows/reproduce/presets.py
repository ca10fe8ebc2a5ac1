"""The presets of ``motionsynth reproduce`` (``configs/reproduce.toml``) and the models each
evaluates."""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, fields, replace
from importlib import resources

from motionsynth.core.errors import ConfigError
from motionsynth.evaluation.classify import ClassifierConfig
from motionsynth.training.config import Config

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

ABLATIONS = {
    "no-attention": (("model.attention=false",), "WGAN-GP without attention"),
    "no-skeleton": (("loss.skeleton=0.0",), "Attention WGAN-GP without skeleton loss"),
    "no-blend": (("loss.blend=0.0",), "Attention WGAN-GP without blend loss"),
}
# Scarcity augments with the two models Table I compares; ablations are measured at 100 %.
SCARCITY_MODELS = ("attention", "lstm")


@dataclass(frozen=True)
class Preset:
    name: str
    subjects: int  # size of the built-in synthetic library (ignored with --data)
    windows_per_group: int | None  # at most this many windows per (subject, action, affect)
    attention: tuple[str, tuple[str, ...]]  # training preset and overrides
    lstm: tuple[str, tuple[str, ...]]
    ablations: tuple[str, ...]
    generator_folds: int
    kfold: int
    classifier: ClassifierConfig
    repetitions: int
    scarcity: tuple[float, ...] = (0.1, 0.2)
    rollout_seconds: tuple[float, ...] = (10.0, 30.0)


def _preset(name: str, table: dict) -> Preset:
    table = dict(table)
    try:
        model = {k: (table[k]["config"], tuple(table.pop(k).get("set", ()))) for k in ("attention", "lstm")}
        preset = Preset(
            name=name,
            classifier=ClassifierConfig(**table.pop("classifier")),
            windows_per_group=table.pop("windows_per_group") or None,
            ablations=tuple(table.pop("ablations")),
            scarcity=tuple(table.pop("scarcity")),
            rollout_seconds=tuple(table.pop("rollout_seconds")),
            **model,
            **table,
        )
    except (KeyError, TypeError) as error:
        known = ", ".join(f.name for f in fields(Preset))
        raise ConfigError(f"configs/reproduce.toml [{name}]: {error} (keys: {known})") from None
    unknown = [a for a in preset.ablations if a not in ABLATIONS]
    if unknown or not all(0 < f < 1 for f in preset.scarcity):
        raise ConfigError(f"configs/reproduce.toml [{name}]: ablations must be among {', '.join(ABLATIONS)} "
                          "and scarcity fractions between 0 and 1")  # fmt: skip
    return preset


def load_presets() -> dict[str, Preset]:
    raw = tomllib.loads(resources.files("motionsynth.configs").joinpath("reproduce.toml").read_text())
    return {name: _preset(name, table) for name, table in raw.items()}


PRESETS = load_presets()


def with_preset(name: str, **changes) -> Preset:
    """A preset with some fields changed (tests, benchmarks)."""
    return replace(PRESETS[name], **changes)


def models(p: Preset, label: str, framed: list[str] = ()) -> dict[str, tuple[str, Config]]:
    """key -> (display name, Config) of every generator the preset evaluates; ``framed``: the
    overrides of :func:`motionsynth.training.config.framing` (seed and chunk length)."""
    control = ["action"] if label == "action" else ["action", "affect"]
    extra = (*framed, f"data.control={json.dumps(control)}")
    name, overrides = p.attention
    # Table I keeps the paper's row names; the report's settings say which preset ("improved") it is
    out = {"attention": ("Attention WGAN-GP", Config.from_toml(name, [*overrides, *extra, "name='attention'"]))}
    name, overrides = p.lstm
    out["lstm"] = ("LSTM", Config.from_toml(name, [*overrides, *extra, "name='lstm'"]))
    for ablation in p.ablations:
        more, display = ABLATIONS[ablation]
        name, overrides = p.attention
        out[ablation] = (display, Config.from_toml(name, [*overrides, *more, *extra, f"name='{ablation}'"]))
    return out
