"""The temporal CNN that recognises actions (or affects) of 100-frame motions.

Used twice in the evaluation (docs/evaluation.md): as the downstream classifier of the paper's
section IV (trained on real, real + generated or generated motions) and as the recognition
network whose penultimate features give FID, diversity and multimodality. No normalisation
layers and no dropout: its output depends on its weights and input alone, so many copies can
be trained side by side as one batched model (evaluation.classify) with the same result as
one by one.
"""

from __future__ import annotations

import torch
from torch import nn

from motionsynth.core.errors import check_shape


class MotionCNN(nn.Module):
    """(B, T, C) -> (B, classes) logits; :meth:`features` gives the (B, features) layer below."""

    def __init__(self, channels: int, classes: int, hidden: int = 48, features: int = 64) -> None:
        super().__init__()
        self.channels, self.classes = channels, classes
        self.body = nn.Sequential(
            nn.Conv1d(channels, hidden, 5, stride=2, padding=2),
            nn.ReLU(),
            nn.Conv1d(hidden, hidden, 5, stride=2, padding=2),
            nn.ReLU(),
            nn.Conv1d(hidden, features, 3, padding=1),
            nn.ReLU(),
        )
        self.head = nn.Linear(features, classes)

    def features(self, motion: torch.Tensor) -> torch.Tensor:
        check_shape("recognition input", motion, (None, None, self.channels))
        return self.body(motion.transpose(1, 2)).mean(dim=-1)

    def forward(self, motion: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(motion))


class StackedMotionCNN(nn.Module):
    """M independent :class:`MotionCNN` s evaluated as one network with grouped convolutions.

    (M, B, T, C) -> (M, B, classes). Each parameter is the M models' parameters stacked along
    its first axis, so model m's output depends on model m's weights only, and an elementwise
    optimiser (Adam) updates each model exactly as if it were trained alone. On a CPU this runs
    M small models 2-4x faster than M separate calls (benchmarks/bench_classify.py).
    """

    def __init__(self, models: list[MotionCNN]) -> None:
        super().__init__()
        first = models[0]
        self.count, self.channels, self.classes = len(models), first.channels, first.classes
        self.specs = [(conv.stride[0], conv.padding[0]) for conv in first.body if isinstance(conv, nn.Conv1d)]
        convs = [[conv for conv in m.body if isinstance(conv, nn.Conv1d)] for m in models]
        self.weights = nn.ParameterList(
            nn.Parameter(torch.cat([c[i].weight.detach() for c in convs])) for i in range(len(self.specs))
        )
        self.biases = nn.ParameterList(
            nn.Parameter(torch.cat([c[i].bias.detach() for c in convs])) for i in range(len(self.specs))
        )
        self.head_weight = nn.Parameter(torch.stack([m.head.weight.detach() for m in models]))  # (M, K, F)
        self.head_bias = nn.Parameter(torch.stack([m.head.bias.detach() for m in models]))  # (M, K)

    def forward(self, motion: torch.Tensor) -> torch.Tensor:
        check_shape("stacked recognition input", motion, (self.count, None, None, self.channels))
        m, b, t, c = motion.shape
        z = motion.permute(1, 0, 3, 2).reshape(b, m * c, t)
        for (stride, padding), weight, bias in zip(self.specs, self.weights, self.biases, strict=True):
            z = torch.relu(nn.functional.conv1d(z, weight, bias, stride=stride, padding=padding, groups=m))
        features = z.mean(dim=-1).view(b, m, -1).transpose(0, 1)  # (M, B, F)
        return torch.einsum("mbf,mkf->mbk", features, self.head_weight) + self.head_bias[:, None]

    def model(self, index: int) -> MotionCNN:
        """Model ``index`` as a plain :class:`MotionCNN`."""
        convs = [w.shape for w in self.weights]
        hidden, features = convs[0][0] // self.count, convs[-1][0] // self.count
        out = MotionCNN(self.channels, self.classes, hidden, features)
        layers = [conv for conv in out.body if isinstance(conv, nn.Conv1d)]
        with torch.no_grad():
            for layer, weight, bias in zip(layers, self.weights, self.biases, strict=True):
                size = weight.shape[0] // self.count
                layer.weight.copy_(weight[index * size : (index + 1) * size])
                layer.bias.copy_(bias[index * size : (index + 1) * size])
            out.head.weight.copy_(self.head_weight[index])
            out.head.bias.copy_(self.head_bias[index])
        return out
