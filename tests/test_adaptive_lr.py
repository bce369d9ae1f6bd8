"""The greedy delta-bar-delta rule of ``gslbench.methods.rfnn.adaptive_lr`` (paper §4.2; Jacobs 1988)."""

from __future__ import annotations

import pytest
import torch

from gslbench.datasets.errors import InputError
from gslbench.methods.rfnn.adaptive_lr import DeltaBarDelta


def _step(opt: DeltaBarDelta, p: torch.Tensor, grad: list[float]) -> None:
    p.grad = torch.tensor(grad, dtype=torch.float64)
    opt.step()


def test_three_steps_by_hand():
    """Increase where signs agree, decrease where they disagree, a rate grown past 1."""
    p = torch.nn.Parameter(torch.tensor([1.0, -1.0, 2.0, 3.0], dtype=torch.float64))
    opt = DeltaBarDelta([p], lr=0.5, kappa=0.75, phi=0.5, theta=0.75)

    # step 1: no averaged gradient yet (bar = 0), so every rate stays 0.5
    _step(opt, p, [1.0, 2.0, -1.0, 0.0])
    assert opt.state[p]["lr"].tolist() == [0.5, 0.5, 0.5, 0.5]
    assert p.tolist() == [0.5, -2.0, 2.5, 3.0]  # w - 0.5 * g
    assert opt.state[p]["bar"].tolist() == [0.25, 0.5, -0.25, 0.0]  # 0.25 * g + 0.75 * 0

    # step 2: bar * g = [0.5, -0.5, 1, 0] -> +kappa, *(1 - phi), +kappa, unchanged
    _step(opt, p, [2.0, -1.0, -4.0, 5.0])
    assert opt.state[p]["lr"].tolist() == [1.25, 0.25, 1.25, 0.5]
    assert p.tolist() == [0.5 - 1.25 * 2.0, -2.0 + 0.25 * 1.0, 2.5 + 1.25 * 4.0, 3.0 - 0.5 * 5.0]
    assert opt.state[p]["bar"].tolist() == [0.6875, 0.125, -1.1875, 1.25]
    assert opt.state[p]["lr"].max() > 1.0  # "greedy": nothing caps a rate at 1

    # step 3: the sign is compared with the *averaged* gradient: synapse 1's last gradient was -1,
    # but its average is +0.125, so g = +1 agrees and its rate grows
    _step(opt, p, [1.0, 1.0, 1.0, -1.0])
    assert opt.state[p]["lr"].tolist() == [2.0, 1.0, 0.625, 0.25]
    assert p.tolist() == [-4.0, -2.75, 6.875, 0.75]


def test_parameters_without_gradient_are_left_alone():
    a = torch.nn.Parameter(torch.ones(2))
    b = torch.nn.Parameter(torch.ones(2))
    opt = DeltaBarDelta([a, b], lr=0.1)
    a.grad = torch.ones(2)
    opt.step()
    assert b.tolist() == [1.0, 1.0] and a.tolist() == pytest.approx([0.9, 0.9])


def test_per_synapse_rates_beat_one_fixed_rate_on_an_ill_conditioned_bowl():
    """Each weight gets its own rate: the flat direction speeds up, the steep one stays stable."""
    curvature = torch.tensor([50.0, 0.01], dtype=torch.float64)

    def run(kappa: float) -> torch.Tensor:
        w = torch.nn.Parameter(torch.tensor([1.0, 1.0], dtype=torch.float64))
        opt = DeltaBarDelta([w], lr=0.01, kappa=kappa, phi=0.5, theta=0.7)
        for _ in range(200):
            opt.zero_grad()
            (0.5 * (curvature * w**2).sum()).backward()
            opt.step()
        return w.detach().abs()

    fixed, adaptive = run(kappa=0.0), run(kappa=0.05)
    assert fixed[1] > 0.97  # a fixed rate small enough for the steep direction crawls in the flat one
    assert adaptive[1] < 0.01 and adaptive[0] < 1e-6


@pytest.mark.parametrize("kwargs", [dict(lr=0.0), dict(kappa=-0.1), dict(phi=1.0), dict(theta=1.5)])
def test_bad_settings_are_refused(kwargs):
    with pytest.raises(InputError, match=next(iter(kwargs))):
        DeltaBarDelta([torch.nn.Parameter(torch.ones(1))], **kwargs)
