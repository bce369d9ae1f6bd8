"""The paper's greedy adaptive learning rates (§4.2) as a :class:`torch.optim.Optimizer`.

Every synapse has its own learning rate, grown while successive gradients agree in sign and
cut when they disagree; nothing caps it, so it may exceed 1 (the paper's "greedy" part). The
rule is Jacobs's delta-bar-delta (1988), the scheme of the paper's reference [16] (Haykin):

* averaged gradient  ``bar(t) = (1 - theta) * g(t) + theta * bar(t - 1)``, ``bar(0) = 0``;
* rate  ``lr(t) = lr(t - 1) + kappa`` if ``bar(t - 1) * g(t) > 0``,
  ``lr(t - 1) * (1 - phi)`` if ``bar(t - 1) * g(t) < 0``, unchanged otherwise;
* weight  ``w(t) = w(t - 1) - lr(t) * g(t)``.

One :meth:`DeltaBarDelta.step` is one update; the RFNN calls it once per full-batch epoch.
"""

from __future__ import annotations

from typing import Callable, Iterable

import torch

from gslbench.datasets.errors import InputError


def check_settings(lr: float, kappa: float, phi: float, theta: float) -> None:
    """Raise :class:`InputError` naming the first delta-bar-delta setting out of range."""
    checks = (("lr", lr, lr > 0, "> 0"), ("kappa", kappa, kappa >= 0, ">= 0"),
              ("phi", phi, 0 <= phi < 1, "in [0, 1)"), ("theta", theta, 0 <= theta < 1, "in [0, 1)"))
    for name, value, ok, allowed in checks:
        if not ok:
            raise InputError(f"delta-bar-delta {name} = {value!r}: must be {allowed}")


class DeltaBarDelta(torch.optim.Optimizer):
    """Delta-bar-delta: one learning rate per synapse, additive increase, multiplicative decrease.

    Parameters
    ----------
    params : iterable of tensors or dicts
        Parameters to optimise (as for any torch optimizer).
    lr : float
        Initial learning rate of every synapse (paper §5.1: 0.002-0.004 worked).
    kappa : float
        Additive increase of a rate when the gradient agrees in sign with the averaged one.
    phi : float
        Fraction in [0, 1) by which a rate is cut when the signs disagree.
    theta : float
        Weight in [0, 1) of the past in the exponentially averaged gradient.

    Notes
    -----
    State per parameter: ``lr`` (the per-synapse rates) and ``bar`` (the averaged gradient),
    both of the parameter's shape. They are created in ``__init__``, so they can be edited
    when a network grows or loses features (:func:`gslbench.methods.rfnn.network.edit_optimizer_state`).
    """

    def __init__(
        self,
        params: Iterable[torch.Tensor] | Iterable[dict],
        lr: float = 0.003,
        kappa: float = 0.01,
        phi: float = 0.5,
        theta: float = 0.7,
    ) -> None:
        check_settings(lr, kappa, phi, theta)
        super().__init__(params, dict(lr=lr, kappa=kappa, phi=phi, theta=theta))
        for group in self.param_groups:
            for p in group["params"]:
                self.state[p] = self.fresh_state(p, group)

    @staticmethod
    def fresh_state(p: torch.Tensor, group: dict) -> dict[str, torch.Tensor]:
        """The state of a synapse that has not been updated yet: rate ``lr``, averaged gradient 0."""
        return {"lr": torch.full_like(p, group["lr"]), "bar": torch.zeros_like(p)}

    @torch.no_grad()
    def step(self, closure: Callable[[], torch.Tensor] | None = None) -> torch.Tensor | None:
        """One update of every rate and weight from the current gradients (``p.grad``)."""
        loss = None
        if closure is not None:
            with torch.enable_grad():
                loss = closure()
        for group in self.param_groups:
            kappa, phi, theta = group["kappa"], group["phi"], group["theta"]
            for p in group["params"]:
                if p.grad is None:
                    continue
                g = p.grad
                state = self.state[p]
                lr, bar = state["lr"], state["bar"]
                agree = bar * g
                lr.add_(kappa * (agree > 0)).mul_(1.0 - phi * (agree < 0))
                p.addcmul_(lr, g, value=-1.0)
                bar.mul_(theta).add_(g, alpha=1.0 - theta)
        return loss
