"""The layers of :class:`gslbench.methods.cnn.LeNetClassifier` that torch does not provide (LeCun et al. 1998)."""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F


class ScaledTanh(nn.Module):
    """LeCun's squashing function, 1.7159 tanh(2x / 3)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return 1.7159 * torch.tanh(x * (2.0 / 3.0))


class Subsampling(nn.Module):
    """LeCun's subsampling layer: per map, (sum of a 2 x 2 block) x coefficient + bias.

    Each unit has 4 input connections sharing the map's one coefficient.
    """

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.coefficient = nn.Parameter(torch.full((channels,), 0.25))
        self.bias = nn.Parameter(torch.zeros(channels))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        summed = F.avg_pool2d(x, 2) * 4.0
        return summed * self.coefficient[:, None, None] + self.bias[:, None, None]
