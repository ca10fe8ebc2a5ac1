"""The paper's deterministic baseline: an LSTM trained by mean squared error."""

from __future__ import annotations

import torch
from torch import nn

from motionsynth.core.errors import check_shape
from motionsynth.models.config import ModelConfig


class LSTMGenerator(nn.Module):
    """Same inputs and outputs as :class:`AttentionGenerator`; frame by frame.

    The LSTM reads the seed (each frame concatenated with the control vector), then runs on
    its own predictions for F frames; each prediction is the previous frame plus a learned
    step. ``noise`` is accepted for the shared interface and ignored: the model is
    deterministic, as in the paper.
    """

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        self.lstm = nn.LSTM(config.channels + config.control, config.lstm_hidden, config.lstm_layers, batch_first=True)
        self.step = nn.Linear(config.lstm_hidden, config.channels)

    def forward(self, prior: torch.Tensor, control: torch.Tensor, noise: torch.Tensor | None = None) -> torch.Tensor:
        c = self.config
        check_shape("prior", prior, (None, c.prior, c.channels))
        check_shape("control", control, (prior.shape[0], c.control))
        inputs = torch.cat([prior, control[:, None, :].expand(-1, c.prior, -1)], dim=-1)
        output, state = self.lstm(inputs)
        frame = prior[:, -1]
        frames = []
        for t in range(c.future):
            if t > 0:
                output, state = self.lstm(torch.cat([frame, control], dim=-1)[:, None, :], state)
            frame = frame + self.step(output[:, -1])
            frames.append(frame)
        return torch.stack(frames, dim=1)
