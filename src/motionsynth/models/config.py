"""The shape of every network, one frozen dataclass stored in every checkpoint."""

from __future__ import annotations

from dataclasses import dataclass, fields

from motionsynth.core.errors import ConfigError
from motionsynth.core.skeleton import SKELETONS

KINDS = ("attention", "kinematic", "lstm")
# options that only the kinematic generator reads: set with another kind, they are refused, not ignored
KINEMATIC_ONLY = (
    "kinematic_output",
    "smoothing",
    "smoothing_by",
    "smoothing_by_body",
    "control_smoothing",
    "detail",
    "detail_bound",
    "step_bound",
    "bound_first",
    "seam_ramp",
    "prefix_noise",
    "prefix_dropout",
    "context",
    "learned_prior",
)


@dataclass(frozen=True)
class ModelConfig:
    """Sizes and switches of the generator, critic and control classifier.

    ``channels`` (C = 3J) and ``control`` (Y) come from the data; ``prior`` and ``future`` are
    the paper's T = 25 frames. ``attention=False`` is the WGAN-GP ablation; ``noise`` is the
    size of the noise vector at the bottleneck (0 = the deterministic literal model;
    docs/deviations.md); ``residual=True`` makes the generator predict offsets from the last seed frame.
    ``kind="kinematic"`` is the improved, skeleton-exact generator (models/kinematic.py).
    """

    kind: str = "attention"
    channels: int = 45
    control: int = 4
    prior: int = 25
    future: int = 25
    hidden: int = 128
    latent: int = 256
    noise: int = 16
    attention: bool = True
    residual: bool = False
    critic_hidden: int = 128
    critic_attention: bool = True
    critic_projection: bool = False  # sequence critic: add a projection of the control onto its pooled features
    critic_global: bool = False  # sequence critic: a small MLP scores the time-averaged features of the whole sequence
    critic_spread: bool = False  # sequence critic: score the spread of pooled features per label (minibatch std)
    critic_lags: tuple[int, ...] = ()  # sequence critic: lags L (frames) of inputs, pose minus pose L frames before
    classifier_hidden: int = 64
    lstm_hidden: int = 256
    lstm_layers: int = 2
    attention_reduction: int = 8
    skeleton: str = "bml15"  # the kinematic generator's tree (core.skeleton.SKELETONS)
    kinematic_output: str = "offset"  # kinematic generator: "offset" from the last pose or "velocity" changes
    smoothing: float = 0.0  # kinematic generator: Gaussian sigma (frames) over its raw outputs; 0 = off
    smoothing_by: tuple[str, ...] = ()  # kinematic generator: "label=sigma" items, a smoothing per label
    smoothing_by_body: str = "all"  # kinematic generator: smoothing_by applies to "all" outputs or the "upper" body's
    control_smoothing: tuple[float, ...] = ()  # from smoothing_by and the data: a sigma per control channel, -1 = none
    detail: int = 0  # kinematic generator: per-frame noise channels of an unsmoothed, bounded detail head; 0 = off
    detail_bound: float = 0.02  # kinematic generator: the detail head's largest change of a unit bone direction
    step_bound: float = 0.0  # kinematic generator: soft bound (tanh) of each bone-direction output; 0 = unbounded
    bound_first: bool = False  # kinematic generator: apply step_bound before the low-pass instead of after it
    seam_ramp: int = 0  # kinematic generator: frames over which a seam-exact first frame's shift fades; 0 = off
    prefix_noise: float = 0.0  # kinematic generator, in training: noise (normalised units) on the seed the encoder sees
    prefix_dropout: float = 0.0  # kinematic generator, in training: chance that a seed frame the encoder sees is zeros
    context: int = 0  # kinematic generator: frames before the seed its encoder reads too, where there are; 0 = off
    learned_prior: bool = False  # kinematic generator: its noise drawn from a Gaussian it learns from the seed's code

    @property
    def noise_inputs(self) -> int:
        """Size of the noise vector one generator call takes: the bottleneck's ``noise`` plus,
        for the kinematic generator's detail head, ``detail`` channels for every future frame."""
        if self.kind == "lstm":
            return 0
        return self.noise + (self.detail * self.future if self.kind == "kinematic" else 0)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(f"model.kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        for f in fields(self):
            value = getattr(self, f.name)
            if (
                isinstance(value, int)
                and not isinstance(value, bool)
                and f.name not in ("noise", "detail", "seam_ramp", "context")
                and value < 1
            ):
                raise ConfigError(f"model.{f.name} must be at least 1, got {value}")
        if self.skeleton not in SKELETONS:
            raise ConfigError(f"model.skeleton must be one of {', '.join(SKELETONS)}, got {self.skeleton!r}")
        if self.kinematic_output not in ("offset", "velocity"):
            raise ConfigError(f"model.kinematic_output must be 'offset' or 'velocity', got {self.kinematic_output!r}")
        if not 0.0 <= self.smoothing <= 10.0:
            raise ConfigError(f"model.smoothing must be between 0 and 10 frames, got {self.smoothing}")
        for item in self.smoothing_by:
            label_smoothing(item)
        if self.kind != "kinematic":
            for f in fields(self):
                if f.name in KINEMATIC_ONLY and getattr(self, f.name) != f.default:
                    raise ConfigError(
                        f"model.{f.name} applies to the kinematic generator only (model.kind 'kinematic'), "
                        f"not model.kind {self.kind!r}"
                    )
        if self.smoothing_by_body not in ("all", "upper"):
            raise ConfigError(f"model.smoothing_by_body must be 'all' or 'upper', got {self.smoothing_by_body!r}")
        if self.control_smoothing and len(self.control_smoothing) != self.control:
            raise ConfigError(
                f"model.control_smoothing has {len(self.control_smoothing)} entries for {self.control} control channels"
            )
        if any(not (s == -1.0 or 0.0 <= s <= 10.0) for s in self.control_smoothing):
            raise ConfigError(
                f"model.control_smoothing entries must be -1 (none) or 0-10 frames, got {self.control_smoothing}"
            )
        if self.detail < 0:
            raise ConfigError(f"model.detail must not be negative, got {self.detail}")
        if not 0.0 < self.detail_bound <= 0.5:
            raise ConfigError(f"model.detail_bound must be in (0, 0.5], got {self.detail_bound}")
        if not 0.0 <= self.step_bound <= 10.0:
            raise ConfigError(f"model.step_bound must be between 0 (off) and 10, got {self.step_bound}")
        if not 0 <= self.seam_ramp <= self.future:
            raise ConfigError(
                f"model.seam_ramp must be between 0 (off) and model.future ({self.future}), got {self.seam_ramp}"
            )
        if not 0.0 <= self.prefix_noise <= 10.0:
            raise ConfigError(f"model.prefix_noise must be between 0 (off) and 10, got {self.prefix_noise}")
        if not 0.0 <= self.prefix_dropout < 1.0:
            raise ConfigError(f"model.prefix_dropout must be in [0, 1), got {self.prefix_dropout}")
        if not 0 <= self.context <= 500:
            raise ConfigError(f"model.context must be between 0 (off) and 500 frames, got {self.context}")
        if any(not 2 <= lag <= 500 for lag in self.critic_lags):
            raise ConfigError(
                f"model.critic_lags must be frame lags of 2 to 500 (1 is the velocity the critic reads already), "
                f"got {list(self.critic_lags)}"
            )
        if self.noise < 0:
            raise ConfigError(f"model.noise must not be negative, got {self.noise}")
        if self.learned_prior and not self.noise:
            raise ConfigError("model.learned_prior needs model.noise > 0 (the noise it learns to draw)")
        if self.prior < 4:
            raise ConfigError(
                f"model.prior must be at least 4 frames (the encoder's stride-2 convolution), got {self.prior}"
            )


def label_value(item: str, key: str, name: str, high: float, unit: str = "") -> tuple[str, float]:
    """One ``"label=value"`` item of the setting ``key`` (value within [0, high]) -> (label, value)."""
    label, sep, value = item.partition("=")
    try:
        number = float(value)
    except ValueError:
        number = -1.0
    if not sep or not label.strip() or not 0.0 <= number <= high:  # NaN too
        raise ConfigError(f"{key} items must be label={name} with {name} 0-{high:g}{unit}, got {item!r}")
    return label.strip(), number


def label_smoothing(item: str) -> tuple[str, float]:
    """One ``model.smoothing_by`` item, ``"label=sigma"`` (sigma in frames, 0-10) -> (label, sigma)."""
    return label_value(item, "model.smoothing_by", "sigma", 10.0, " frames")
