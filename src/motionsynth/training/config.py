"""Run configuration: frozen, typed dataclasses loaded from TOML with dotted overrides.

``Config.from_toml(path, overrides=["train.iterations=100"])``. Unknown keys are rejected
with the list of valid ones; values are checked against the field's type. The resolved
config is written to the run folder and embedded in every checkpoint.
"""

from __future__ import annotations

import json
import re
import sys
from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any, get_type_hints

from motionsynth.core.errors import ConfigError
from motionsynth.models.config import ModelConfig, label_value

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib


def label_contact_weight(item: str) -> tuple[str, float]:
    """One ``loss.contact_by`` item, ``"label=weight"`` (0-100) -> (label, weight)."""
    return label_value(item, "loss.contact_by", "weight", 100.0)


@dataclass(frozen=True)
class LossConfig:
    """Weights of the loss terms (Eqs. 6-11); a weight of 0 switches a term off (ablations)."""

    gradient_penalty: float = 10.0
    skeleton: float = 1.0
    blend: float = 1.0
    classification: float = 1.0
    skeleton_form: str = "length"  # "length" (default: docs/deviations.md), "relative", or "vector" (Eq. 9 literally)
    blend_form: str = "position"  # "position" (Eq. 10) or "velocity" (first frame vs the seed's constant-velocity step)
    blend_seams: str = "first"  # rollout trainer: "first" (after the real seed) or "every" seam of a rollout, averaged
    speed: float = 0.0  # rollout trainer: each chunk's mean joint speed after a real seed against the real window's
    contact: float = 0.0  # rollout trainer: ankles sliding on the ground faster than in the real window
    contact_seeds: str = "real"  # rollout trainer: the contact term after "real" seeds only, or "all" seeds
    # rollout trainer: "label=weight" items, the contact term's weight for that label's rollouts
    contact_by: tuple[str, ...] = ()
    contact_weights: tuple[float, ...] = ()  # from contact_by and the data: a weight per channel, -1 = loss.contact
    # rollout trainer: each control's share of bent frames after replayed seeds against its real windows'
    posture: float = 0.0
    spectrum: float = 0.0  # rollout trainer: NPSS of each control's rollouts (all seeds) against its real windows
    phase: float = 0.0  # rollout trainer: each control's mean joint speed at each frame of the chunk, asked to be flat
    phase_of: str = "angle"  # the phase term's speed: of the joint "angle"s or of the joints' "position"s
    phase_on: tuple[str, ...] = ()  # the labels whose rollouts the phase term judges; () = every control
    phase_channels: tuple[int, ...] = ()  # from phase_on and the data: the control channels of its labels
    diversity: float = 0.0  # rollout trainer: pairs of rollouts from one seed with other noise should differ (DSGAN)
    diversity_bound: float = 0.5  # the most the diversity term asks for: output / noise distance ratio
    coverage: float = 0.0  # rollout trainer: per control, MMD of generated vs real chunks in the classifier's features
    twin: float = 0.0  # rollout trainer: TAC-GAN's twin classifier, learnt on generated chunks; the generator gains -twin x its CE
    classification_target: str = "label"  # rollout trainer: "label" or "real" (the belief on the real chunk)
    classification_over: str = "chunk"  # rollout trainer: Eq. 11 per "chunk", or on the "rollout"'s mean chunk logits
    classification_windows: str = "aligned"  # rollout trainer: Eq. 11 on each chunk, or on windows "shifted" over seams
    reconstruction: float = 0.0  # rollout trainer: rebuild real windows from their posterior's noise (cVAE-GAN)
    reconstruction_kl: float = 0.01  # the posterior's KL from the prior (model.learned_prior's, else the standard normal), per unit of loss.reconstruction
    reconstruction_share: float = 0.5  # the share of the rollouts from real seeds whose noise the posterior gives
    posterior_prior: str = "learned"  # with model.learned_prior: the posterior's KL is from that "learned" prior, or
    # from the "standard" normal as without one, the learned prior then fitted to the (detached) posterior apart

    def __post_init__(self) -> None:
        if self.skeleton_form not in ("length", "relative", "vector"):
            raise ConfigError(
                f"loss.skeleton_form must be 'length', 'relative' or 'vector', got {self.skeleton_form!r}"
            )
        if self.blend_form not in ("position", "velocity"):
            raise ConfigError(f"loss.blend_form must be 'position' or 'velocity', got {self.blend_form!r}")
        if self.blend_seams not in ("first", "every"):
            raise ConfigError(f"loss.blend_seams must be 'first' or 'every', got {self.blend_seams!r}")
        if self.classification_target not in ("label", "real"):
            raise ConfigError(
                f"loss.classification_target must be 'label' or 'real', got {self.classification_target!r}"
            )
        if not 0.0 <= self.reconstruction_share <= 1.0:
            raise ConfigError(f"loss.reconstruction_share must be within [0, 1], got {self.reconstruction_share}")
        if self.posterior_prior not in ("learned", "standard"):
            raise ConfigError(f"loss.posterior_prior must be 'learned' or 'standard', got {self.posterior_prior!r}")
        if self.contact_seeds not in ("real", "all"):
            raise ConfigError(f"loss.contact_seeds must be 'real' or 'all', got {self.contact_seeds!r}")
        for item in self.contact_by:
            label_contact_weight(item)
        if self.contact_by and not self.contact > 0:
            raise ConfigError(
                f"loss.contact_by gives some labels a contact weight of their own ({', '.join(self.contact_by)}), "
                "but loss.contact is 0: set loss.contact above 0 too (the weight of the other labels' rollouts)"
            )
        if self.classification_over not in ("chunk", "rollout"):
            raise ConfigError(
                f"loss.classification_over must be 'chunk' or 'rollout', got {self.classification_over!r}"
            )
        if self.phase_of not in ("position", "angle"):
            raise ConfigError(f"loss.phase_of must be 'position' or 'angle', got {self.phase_of!r}")
        if self.phase_on and not self.phase:
            raise ConfigError(
                f"loss.phase_on names the labels the phase term judges ({', '.join(self.phase_on)}), "
                "but loss.phase is 0: set loss.phase above 0 too"
            )
        if self.classification_windows not in ("aligned", "shifted"):
            raise ConfigError(
                f"loss.classification_windows must be 'aligned' or 'shifted', got {self.classification_windows!r}"
            )
        for name in ("gradient_penalty", "skeleton", "blend", "classification", "speed", "contact", "posture", "spectrum", "phase",
                     "diversity", "diversity_bound", "coverage", "twin", "reconstruction", "reconstruction_kl"):  # fmt: skip
            if not getattr(self, name) >= 0:  # NaN too
                raise ConfigError(f"loss.{name} must not be negative (a weight of 0 switches it off), got "
                                  f"{getattr(self, name)}")  # fmt: skip


@dataclass(frozen=True)
class TrainConfig:
    """Algorithm 1's numbers (paper defaults) and the run's bookkeeping."""

    iterations: int = 20000
    batch_size: int = 64
    n_critic: int = 6
    n_generator: int = 2
    lr: float = 0.005
    critic_lr: float = 0.0  # the critics' own learning rate (two time-scale update rule); 0 = train.lr
    beta1: float = 0.0
    beta2: float = 0.9
    seed: int = 0
    log_every: int = 10
    checkpoint_every: int = 500
    sample_every: int = 1000
    keep_checkpoints: int = 3
    device: str = "auto"
    tensorboard: bool = False
    threads: int = 0  # torch CPU threads; 0 leaves torch's default
    lr_decay_from: float = 1.0  # every learning rate falls linearly to 0 from this share of training on; 1 = off
    ema: float = 0.0  # decay of an exponential moving average of the generator's weights; 0 = off
    ema_warmup: float = 10.0  # the decay after n updates is min(ema, (1 + n) / (ema_warmup + n)): lower averages longer
    max_seconds: float = 0.0  # stop (with a checkpoint) after this much training time; 0 = no limit
    algorithm: str = "paper"  # "paper" (Algorithm 1) or "rollout" (the improved trainer, training/rollout.py)
    rollout_chunks: int = 4  # rollout: generator calls per training sequence (25 + 4 x 25 = 125 frames)
    replay: float = 0.5  # rollout: share of generator seeds taken from the generator's own earlier rollouts
    replay_from: float = 0.0  # rollout: no seed is replayed before this share of training (iterations or max_seconds)
    replay_until: float = 1.0  # rollout: nor from this share on: the end of the training sees real seeds only
    replay_critic: bool = False  # rollout: a second critic for the rollouts from replayed seeds
    # rollout: 0 draws replayed seeds evenly from the buffer (most are one rollout deep); N draws them in proportion
    # to how many rollouts deep each is, among those under N deep, so training sees up to N rollouts into a run
    replay_depth: int = 0
    critic_seed_frames: int = -1  # rollout: the seed's last frames the critic sees before the rollout; -1 = all
    random_seams: int = 0  # rollout: the fewest of each call's frames a training rollout keeps (drawn); 0 = all
    mirror: float = 0.5  # rollout: share of real training sequences mirrored left/right
    balance: float = 0.0  # draw pairs of class c (data.control's first label) ~ count(c) ** -balance: 0 as in the data, 1 every class equally

    @property
    def critics_lr(self) -> float:
        """The critics' learning rate: ``critic_lr``, or ``lr`` where that is 0."""
        return self.critic_lr or self.lr

    def __post_init__(self) -> None:
        for name in (
            "iterations",
            "batch_size",
            "n_critic",
            "n_generator",
            "log_every",
            "checkpoint_every",
            "sample_every",
            "keep_checkpoints",
        ):
            if getattr(self, name) < 1:
                raise ConfigError(f"train.{name} must be at least 1, got {getattr(self, name)}")
        if not self.lr > 0:
            raise ConfigError(f"train.lr must be positive, got {self.lr}")
        if not self.critic_lr >= 0:  # NaN too
            raise ConfigError(f"train.critic_lr must be positive, or 0 for train.lr, got {self.critic_lr}")
        if not 0.0 <= self.ema < 1.0:
            raise ConfigError(f"train.ema must be in [0, 1), got {self.ema}")
        if not self.ema_warmup > 1.0:
            raise ConfigError(f"train.ema_warmup must be more than 1, got {self.ema_warmup}")
        if self.algorithm not in ("paper", "rollout"):
            raise ConfigError(f"train.algorithm must be 'paper' or 'rollout', got {self.algorithm!r}")
        if not self.max_seconds >= 0 or self.rollout_chunks < 1:  # NaN too
            raise ConfigError("train.max_seconds must not be negative and train.rollout_chunks must be at least 1")
        for name in ("replay", "replay_from", "replay_until", "mirror", "balance", "lr_decay_from"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"train.{name} must be in [0, 1], got {getattr(self, name)}")
        for name in ("beta1", "beta2"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise ConfigError(f"train.{name} (Adam) must be in [0, 1), got {getattr(self, name)}")
        if self.replay_until <= self.replay_from:
            raise ConfigError(
                f"train.replay_until ({self.replay_until}) must be more than train.replay_from ({self.replay_from})"
            )
        if self.replay_depth < 0:
            raise ConfigError(f"train.replay_depth must be 0 (an even draw) or more, got {self.replay_depth}")
        if self.critic_seed_frames < -1:
            raise ConfigError(
                f"train.critic_seed_frames must be -1 (the whole seed) or more, got {self.critic_seed_frames}"
            )
        if self.threads < 0:
            raise ConfigError(f"train.threads must be 0 (torch's default) or more, got {self.threads}")
        if self.device not in ("auto", "cpu", "cuda", "mps") and not re.fullmatch(r"cuda:\d+", self.device):
            raise ConfigError(f"train.device must be auto, cpu, cuda, mps or cuda:N, got {self.device!r}")


@dataclass(frozen=True)
class DataConfig:
    """Which labels condition the model and how training pairs are cut from windows."""

    control: tuple[str, ...] = ("action",)
    pair_stride: int = 5

    def __post_init__(self) -> None:
        if not self.control:
            raise ConfigError("data.control needs at least one label field, e.g. ['action']")
        if self.pair_stride < 1:
            raise ConfigError(f"data.pair_stride must be at least 1, got {self.pair_stride}")


@dataclass(frozen=True)
class Config:
    """Everything a training run needs: model, loss, training and data settings.

    Example:
        >>> import motionsynth
        >>> config = motionsynth.Config.from_toml("improved", ["train.iterations=100", "model.hidden=64"])
        >>> config.model.kind, config.model.hidden, config.train.iterations
        ('kinematic', 64, 100)
    """

    name: str = "run"
    model: ModelConfig = field(default_factory=ModelConfig)
    loss: LossConfig = field(default_factory=LossConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    data: DataConfig = field(default_factory=DataConfig)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Config:
        return _build(cls, data, "")

    @classmethod
    def from_toml(cls, path: str | Path, overrides: list[str] = ()) -> Config:
        data = _read_toml(path)
        for item in overrides:
            _apply_override(data, item)
        return cls.from_dict(data)

    def __post_init__(self) -> None:
        m, t = self.model, self.train
        if m.kind != "lstm" and t.algorithm == "paper" and t.n_generator > 1 and m.future != m.prior:
            raise ConfigError(
                f"model.future ({m.future}) must equal model.prior ({m.prior}) for train.algorithm 'paper': "
                "Algorithm 1 feeds the generator's output back to it as the next seed (train.n_generator > 1)"
            )
        if self.rollout_training and t.replay > 0 and t.rollout_chunks * m.future < m.prior:
            raise ConfigError(
                f"train.rollout_chunks x model.future ({t.rollout_chunks} x {m.future}) must be at least model.prior "
                f"({m.prior}): replayed seeds are the last prior frames of a rollout (or set train.replay=0)"
            )
        for term in ("speed", "contact", "posture", "spectrum", "phase", "diversity", "coverage", "twin",
                     "reconstruction"):  # fmt: skip
            if getattr(self.loss, term) and not self.rollout_training:
                raise ConfigError(
                    f"loss.{term} applies to train.algorithm 'rollout' only (it judges the rollouts of its "
                    f"generator step), not model.kind {m.kind!r} with train.algorithm {t.algorithm!r}"
                )
        for key, default, reason in (
            ("classification_target", "label", "its targets are the real windows of its rollouts"),
            ("classification_over", "chunk", "the chunks of its rollouts"),
            ("classification_windows", "aligned", "the seams of its rollouts"),
        ):
            if getattr(self.loss, key) != default and not self.rollout_training:
                raise ConfigError(
                    f"loss.{key} = {getattr(self.loss, key)!r} applies to train.algorithm 'rollout' only ({reason}), "
                    f"not model.kind {m.kind!r} with train.algorithm {t.algorithm!r}"
                )
        if self.loss.classification_windows == "shifted" and m.prior < m.future - 1:
            raise ConfigError(
                f"loss.classification_windows = 'shifted' starts a window up to model.future - 1 ({m.future - 1}) "
                f"frames into the seed, which has model.prior = {m.prior} frames"
            )
        if t.replay_critic and not (self.rollout_training and t.replay > 0):
            raise ConfigError(
                "train.replay_critic judges the rollouts from replayed seeds: it needs train.algorithm 'rollout' "
                f"and train.replay > 0, got train.algorithm {t.algorithm!r} and train.replay {t.replay}"
            )
        if t.replay_depth and not self.rollout_training:  # with train.replay = 0 it has nothing to draw: harmless
            raise ConfigError(
                "train.replay_depth chooses which of the rollout trainer's ends are replayed as seeds: it needs "
                f"train.algorithm 'rollout', got train.algorithm {t.algorithm!r}"
            )
        if t.random_seams:
            self._check_random_seams()
        if t.critic_seed_frames != -1 and not self.rollout_training:
            raise ConfigError(
                "train.critic_seed_frames is the part of the seed the rollout trainer's critic sees: it needs "
                f"train.algorithm 'rollout', got train.algorithm {t.algorithm!r}"
            )
        if t.critic_seed_frames > m.prior:
            raise ConfigError(
                f"train.critic_seed_frames ({t.critic_seed_frames}) must be at most the seed's model.prior "
                f"({m.prior}) frames, or -1 for the whole seed"
            )
        if self.loss.diversity and not m.noise:
            raise ConfigError("loss.diversity needs the generator's noise input (model.noise > 0): it asks "
                              "rollouts from one seed with other noise to differ")  # fmt: skip
        if self.loss.reconstruction and not m.noise:
            raise ConfigError("loss.reconstruction needs the generator's noise input (model.noise > 0): its "
                              "posterior encoder gives that noise")  # fmt: skip
        if self.loss.posterior_prior != "learned" and not m.learned_prior:
            raise ConfigError("loss.posterior_prior chooses the Gaussian of model.learned_prior's KL term: it needs "
                              "model.learned_prior = true")  # fmt: skip
        if m.learned_prior and not self.loss.reconstruction:
            raise ConfigError("model.learned_prior learns its Gaussian from the posterior encoder's noise of real "
                              "futures: it needs loss.reconstruction > 0")  # fmt: skip
        for name in ("critic_projection", "critic_global", "critic_spread", "critic_lags"):
            if getattr(m, name) and not self.rollout_training:
                raise ConfigError(
                    f"model.{name} applies to the sequence critic of train.algorithm 'rollout' only, "
                    f"not model.kind {m.kind!r} with train.algorithm {t.algorithm!r}"
                )

    def _check_random_seams(self) -> None:
        """``train.random_seams``: the rollout trainer only, 1 to model.future frames, and none of
        the terms that read the rollout call by call."""
        m, t = self.model, self.train
        if not self.rollout_training:
            raise ConfigError(
                "train.random_seams cuts the rollout trainer's generator calls: it needs train.algorithm 'rollout', "
                f"got model.kind {m.kind!r} with train.algorithm {t.algorithm!r}"
            )
        if not 1 <= t.random_seams <= m.future:
            raise ConfigError(
                f"train.random_seams must be 0 (off) or 1 to model.future ({m.future}) frames, got {t.random_seams}"
            )
        clashes = [
            name
            for name, on in (
                ("loss.speed", self.loss.speed),
                ("loss.phase", self.loss.phase),
                ("model.learned_prior", m.learned_prior),
            )
            if on
        ]
        if clashes:
            raise ConfigError(
                f"train.random_seams cannot be combined with {', '.join(clashes)}, which read the rollout one "
                f"generator call of model.future ({m.future}) frames at a time"
            )

    @property
    def rollout_training(self) -> bool:
        """Whether the run trains on its own rollouts (training/rollout.py, with the sequence
        critic): ``train.algorithm = 'rollout'`` for any generator but the LSTM."""
        return self.model.kind != "lstm" and self.train.algorithm == "rollout"

    def to_dict(self) -> dict:
        return asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    def with_data_shape(self, channels: int, control: int) -> Config:
        return replace(self, model=replace(self.model, channels=channels, control=control))


PRESETS = ("paper", "improved", "quickstart", "lstm", "smoke")


def framing(window: int, seed_frames: int) -> list[str]:
    """The overrides that fit a model to windows of ``window`` frames continued from their
    first ``seed_frames``: the paper's T (model.prior = model.future = seed frames) and as many
    rollout chunks as fit after the seed (the paper's 125 = 25 + 4 x 25). A framing that leaves
    no room for one chunk is a ConfigError."""
    if seed_frames < 4 or window < 2 * seed_frames:
        raise ConfigError(
            f"--window {window} with --seed-frames {seed_frames}: the seed needs at least 4 frames and the window "
            "at least twice the seed (a seed and one generated chunk as long)"
        )
    chunks = (window - seed_frames) // seed_frames
    return [f"model.prior={seed_frames}", f"model.future={seed_frames}", f"train.rollout_chunks={chunks}"]


def _read_toml(path: str | Path) -> dict:
    """A TOML file, or a preset shipped with the package (paper, improved, quickstart, lstm, smoke)."""
    path = Path(path)
    if path.is_file():
        text = path.read_text()
    elif path.stem in PRESETS and not path.exists():
        text = resources.files("motionsynth.configs").joinpath(f"{path.stem}.toml").read_text()
    else:
        raise ConfigError(f"config {path} does not exist; give a TOML file or a preset: {', '.join(PRESETS)}")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML ({error})") from None


def _apply_override(data: dict, item: str) -> None:
    """``section.key=value``; the value is TOML (``true``, ``0.5``, ``'x'``) or a bare string."""
    key, sep, raw = item.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set expects key=value, got {item!r}")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    target = data
    parts = key.strip().split(".")
    for part in parts[:-1]:
        target = target.setdefault(part, {})
        if not isinstance(target, dict):
            raise ConfigError(f"--set {key}: {part} is not a section")
    target[parts[-1]] = value


def _build(kind: type, data: dict, prefix: str):
    if not isinstance(data, dict):
        raise ConfigError(f"{prefix.rstrip('.') or 'config'} must be a table")
    hints = get_type_hints(kind)
    names = [f.name for f in fields(kind)]
    unknown = [k for k in data if k not in names]
    if unknown:
        raise ConfigError(
            f"unknown config key {prefix}{unknown[0]}; valid keys here: {', '.join(prefix + n for n in names)}"
        )
    values = {}
    for name, raw in data.items():
        hint = hints[name]
        if is_dataclass(hint):
            values[name] = _build(hint, raw, f"{prefix}{name}.")
        else:
            values[name] = _coerce(raw, hint, f"{prefix}{name}")
    try:
        return kind(**values)
    except TypeError as error:
        raise ConfigError(f"{prefix or 'config'}: {error}") from None


def _coerce(value: Any, hint: Any, key: str) -> Any:
    if hint is bool:
        if isinstance(value, bool):
            return value
    elif hint is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif hint is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif hint is str:
        if isinstance(value, str):
            return value
    elif getattr(hint, "__origin__", None) is tuple and hint.__args__[0] is float:
        if isinstance(value, (list, tuple)) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
        ):
            return tuple(float(v) for v in value)
    elif getattr(hint, "__origin__", None) is tuple and hint.__args__[0] is int:
        if isinstance(value, (list, tuple)) and all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            return tuple(value)
    elif getattr(hint, "__origin__", None) is tuple:
        if isinstance(value, str):
            value = [v.strip() for v in value.split(",") if v.strip()]
        if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
            return tuple(value)
    name = getattr(hint, "__name__", str(hint))
    raise ConfigError(f"config key {key} must be {name}, got {value!r}")
