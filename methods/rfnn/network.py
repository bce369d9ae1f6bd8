"""The region- and feature-based neural network (paper §3) as a torch module.

* **Regions** (§3.1): rectangles of the input image, overlapping or not, each with its own
  hidden layer.
* **Features** (§3.2): a feature is one hidden neuron with its own patch-sized feature weight
  matrix (FWM) and bias, convolved over its region; the patch moves ``patch - overlap`` pixels
  (the paper's 5 x 5 patch with overlap 4 moves 1 pixel).
* **FEM** (§3.3): a feature's outputs at every position form its feature element matrix, and
  every FEM element is connected to every output neuron, either **uncoupled** (one weight per
  element and output) or **coupled** (one weight per feature and output, shared by all its
  elements: the output sees "how many times a feature matches"). A coupled weight is stored
  as the FEM size times the shared per-element weight, and multiplies the FEM's mean: the
  same function, but its gradient has the scale of an uncoupled weight's instead of being
  summed over every element, so one learning-rate rule suits both (with the sum, the greedy
  rates saturated every output within a few epochs).

The forward pass is one ``conv2d`` and one matrix product per region; nothing loops over
positions. The output units' non-linearity (a sigmoid) is left to the loss and the caller:
:meth:`RFNN.forward` returns the output neurons' net inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import torch
from torch import nn
from torch.nn import functional as F

#: hidden-unit non-linearities: the paper's sigmoid, or ReLU as a modern option
ACTIVATIONS: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {"sigmoid": torch.sigmoid, "relu": torch.relu}


@dataclass(frozen=True)
class Region:
    """A rectangle of the input image with its own hidden layer (§3.1).

    Attributes
    ----------
    row0, col0 : int
        First row and column (row 0 of the paper's characters is the south edge).
    n_rows, n_cols : int
        Size in pixels.
    """

    row0: int
    col0: int
    n_rows: int
    n_cols: int

    def positions(self, patch: tuple[int, int], stride: tuple[int, int]) -> tuple[int, int]:
        """Rows and columns of patch positions (the FEM's shape); partial positions are dropped."""
        return ((self.n_rows - patch[0]) // stride[0] + 1, (self.n_cols - patch[1]) // stride[1] + 1)


class RFNN(nn.Module):
    """Regions, features and FEM-to-output weights; returns the output neurons' net inputs.

    Parameters
    ----------
    regions : sequence of Region
        The regions; each has its own FWMs, hidden biases and FEM-to-output weights.
    features : sequence of int
        Features (hidden neurons) of each region.
    patch : (int, int)
        FWM rows and columns.
    stride : (int, int)
        How far a patch moves between positions: ``patch - overlap``.
    n_outputs : int
        Output neurons (one per room).
    coupled : bool
        Coupled FEM-to-output weights (one per feature and output) instead of uncoupled.
    activation : {"sigmoid", "relu"}
        Hidden-unit non-linearity.
    init_scale : float
        Size of the initial weights (see Notes).
    generator : torch.Generator
        Source of the initial weights.
    dtype : torch.dtype
        Parameter type.

    Notes
    -----
    Small initial weights that do not saturate (§5.1): FWM weights are uniform in
    ``±init_scale / sqrt(patch rows * patch cols)`` and FEM-to-output weights in
    ``±init_scale / sqrt(fan-in)``, the fan-in being an output's FEM elements (uncoupled) or
    FEM means (coupled), so that with every FEM element near 0.5 an output's initial net
    input has a standard deviation of about ``0.29 * init_scale``. Biases start at 0.
    """

    def __init__(
        self,
        regions: Sequence[Region],
        features: Sequence[int],
        patch: tuple[int, int],
        stride: tuple[int, int],
        n_outputs: int,
        coupled: bool,
        activation: str,
        init_scale: float,
        generator: torch.Generator,
        dtype: torch.dtype = torch.float32,
    ) -> None:
        super().__init__()
        self.regions = tuple(regions)
        self.patch = tuple(patch)
        self.stride = tuple(stride)
        self.n_outputs = n_outputs
        self.coupled = coupled
        self.activation = activation
        self.init_scale = init_scale
        self.fwm = nn.ParameterList()
        self.hidden_bias = nn.ParameterList()
        self.out_weight = nn.ParameterList()
        out_range = init_scale / self._output_fan_in(features) ** 0.5
        for region, n in zip(self.regions, features):
            self.fwm.append(nn.Parameter(self._uniform((n, *self.patch), self._fwm_range(), generator, dtype)))
            self.hidden_bias.append(nn.Parameter(torch.zeros(n, dtype=dtype)))
            self.out_weight.append(nn.Parameter(self._uniform(self._out_shape(region, n), out_range, generator, dtype)))
        self.out_bias = nn.Parameter(torch.zeros(n_outputs, dtype=dtype))

    # ------------------------------------------------------------------ shapes
    def fem_shape(self, region: Region) -> tuple[int, int]:
        """Rows and columns of a feature's FEM in ``region``."""
        return region.positions(self.patch, self.stride)

    def _out_shape(self, region: Region, n_features: int) -> tuple[int, ...]:
        if self.coupled:
            return (n_features, self.n_outputs)
        return (n_features, *self.fem_shape(region), self.n_outputs)

    def _output_fan_in(self, features: Sequence[int]) -> int:
        """Inputs of an output neuron: FEM elements (uncoupled) or FEM means (coupled)."""
        if self.coupled:
            return sum(features)
        return sum(n * math.prod(self.fem_shape(region)) for region, n in zip(self.regions, features))

    def _fwm_range(self) -> float:
        return self.init_scale / (self.patch[0] * self.patch[1]) ** 0.5

    @staticmethod
    def _uniform(
        shape: tuple[int, ...], half_range: float, generator: torch.Generator, dtype: torch.dtype
    ) -> torch.Tensor:
        return (torch.rand(shape, generator=generator, dtype=dtype) * 2.0 - 1.0) * half_range

    @property
    def features(self) -> tuple[int, ...]:
        """Current number of features of each region."""
        return tuple(int(w.shape[0]) for w in self.fwm)

    # ------------------------------------------------------------------ forward
    def fems(self, x: torch.Tensor) -> list[torch.Tensor]:
        """Each region's FEMs, of shape (n_sets, n_features, fem_rows, fem_cols).

        Parameters
        ----------
        x : tensor of shape (n_sets, H, W)
        """
        act = ACTIVATIONS[self.activation]
        out = []
        for region, fwm, bias in zip(self.regions, self.fwm, self.hidden_bias):
            crop = x[:, None, region.row0 : region.row0 + region.n_rows, region.col0 : region.col0 + region.n_cols]
            out.append(act(F.conv2d(crop, fwm[:, None], bias, stride=self.stride)))
        return out

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Net inputs of the output neurons, of shape (n_sets, n_outputs), for images (n_sets, H, W)."""
        net = self.out_bias.expand(x.shape[0], -1)
        for fem, weight in zip(self.fems(x), self.out_weight):
            if self.coupled:  # §3.3: one weight per feature and output, "how many times a feature matches"
                net = net + fem.mean(dim=(2, 3)) @ weight
            else:
                net = net + fem.flatten(1) @ weight.reshape(-1, self.n_outputs)
        return net

    # ------------------------------------------------------------------ grow / prune (§3)
    def resize_region(
        self,
        region: int,
        keep: Sequence[int],
        n_new: int,
        generator: torch.Generator,
        optimizer: torch.optim.Optimizer | None = None,
    ) -> None:
        """Keep some features of a region, in order, and append ``n_new`` fresh ones.

        A fresh feature's FWM is drawn as at initialization and its FEM-to-output weights are
        0, so adding a feature leaves the network's outputs unchanged until training moves
        them. Every kept weight, and its optimizer state, is kept exactly.
        """
        keep_idx = torch.as_tensor(list(keep), dtype=torch.long)
        dtype = self.out_bias.dtype
        rows = {
            "fwm": self._uniform((n_new, *self.patch), self._fwm_range(), generator, dtype),
            "hidden_bias": torch.zeros(n_new, dtype=dtype),
            "out_weight": torch.zeros(self._out_shape(self.regions[region], n_new), dtype=dtype),
        }
        for name, new_rows in rows.items():
            plist: nn.ParameterList = getattr(self, name)
            old = plist[region]
            new = nn.Parameter(torch.cat([old.detach()[keep_idx], new_rows]))
            plist[region] = new
            if optimizer is not None:
                edit_optimizer_state(optimizer, old, new, keep_idx, n_new)

    # ------------------------------------------------------------------ size
    def synapse_counts(self) -> dict[str, dict[str, int]]:
        """Per-layer ``connections``, ``free_parameters`` and ``biases`` (the latter two include biases).

        Connections are the paper's count (§5.2): an FWM's weights once (the feature is one
        neuron), and one connection per FEM element and output whether coupled or not.
        """
        ih = {"connections": 0, "free_parameters": 0, "biases": 0}
        fo = {"connections": 0, "free_parameters": 0, "biases": self.n_outputs}
        for region, n in zip(self.regions, self.features):
            rows, cols = self.fem_shape(region)
            ih["connections"] += n * self.patch[0] * self.patch[1]
            ih["biases"] += n
            fo["connections"] += n * rows * cols * self.n_outputs
            fo["free_parameters"] += n * self.n_outputs * (1 if self.coupled else rows * cols)
        ih["free_parameters"] = ih["connections"] + ih["biases"]
        fo["free_parameters"] += fo["biases"]
        return {"input_to_hidden": ih, "fem_to_output": fo}


def output_loss(net: torch.Tensor, target: torch.Tensor, kind: str) -> torch.Tensor:
    """Training loss of output net inputs ``net`` against ``target``, both (n_sets, n_outputs).

    ``"squared"``: the paper's back-propagated error ``0.5 * sum (sigmoid(net) - target)**2``;
    ``"cross_entropy"``: binary cross-entropy of the sigmoid outputs (a modern option). Both
    are summed over outputs and averaged over sets, so the learning rate does not depend on
    the number of training sets.
    """
    if kind == "squared":
        return 0.5 * ((torch.sigmoid(net) - target) ** 2).sum() / len(net)
    return F.binary_cross_entropy_with_logits(net, target, reduction="sum") / len(net)


def edit_optimizer_state(
    optimizer: torch.optim.Optimizer, old: nn.Parameter, new: nn.Parameter, keep: torch.Tensor, n_new: int
) -> None:
    """Move ``old``'s optimizer state to ``new`` = ``old[keep]`` followed by ``n_new`` fresh rows.

    State tensors of the parameter's shape are cut the same way; a fresh row gets what a
    synapse that was never updated has: the initial rate for per-synapse rates and step sizes
    (``lr`` of :class:`~gslbench.methods.rfnn.adaptive_lr.DeltaBarDelta`, ``step_size`` of Rprop), 0 for
    everything else (averaged gradients, moments). Scalar state (step counts) is kept.
    """
    for group in optimizer.param_groups:
        for i, p in enumerate(group["params"]):
            if p is old:
                group["params"][i] = new
                state = optimizer.state.pop(old, {})
                optimizer.state[new] = {
                    key: _edit_rows(value, old.shape, keep, n_new, group["lr"] if key in ("lr", "step_size") else 0.0)
                    for key, value in state.items()
                }
                return
    raise ValueError("parameter not in optimizer")


def _edit_rows(value: object, shape: torch.Size, keep: torch.Tensor, n_new: int, fill: float) -> object:
    if not isinstance(value, torch.Tensor) or value.shape != shape:
        return value
    fresh = torch.full((n_new, *shape[1:]), fill, dtype=value.dtype)
    return torch.cat([value[keep], fresh])
