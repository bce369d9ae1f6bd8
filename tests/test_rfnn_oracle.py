"""The RFNN's torch forward pass and gradients against a slow, independent numpy oracle.

The oracle loops over sets, regions, features, patch positions and patch pixels, exactly as
the paper describes the network (§3.1-3.3), and back-propagates by hand.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gslbench.methods.rfnn.network import RFNN, Region, output_loss


def _act(z: float, activation: str) -> tuple[float, float]:
    """Activation and its derivative at z."""
    if activation == "sigmoid":
        s = 1.0 / (1.0 + np.exp(-z))
        return s, s * (1.0 - s)
    return max(z, 0.0), float(z > 0)


def oracle(x, target, regions, fwm, hbias, out_w, out_b, patch, stride, coupled, activation, loss):
    """Loops: outputs, FEMs and the loss gradients of every parameter (numpy, float64)."""
    n_sets, n_out = target.shape
    (ph, pw), (sh, sw) = patch, stride
    fems, dfems = [], []
    net = np.tile(out_b, (n_sets, 1)).astype(np.float64)
    for r, reg in enumerate(regions):
        n_feat = fwm[r].shape[0]
        rows, cols = (reg.n_rows - ph) // sh + 1, (reg.n_cols - pw) // sw + 1
        h = np.zeros((n_sets, n_feat, rows, cols))
        dh_dz = np.zeros_like(h)
        for n in range(n_sets):
            for f in range(n_feat):
                for i in range(rows):
                    for j in range(cols):
                        z = hbias[r][f]
                        for a in range(ph):
                            for b in range(pw):
                                z += fwm[r][f, a, b] * x[n, reg.row0 + i * sh + a, reg.col0 + j * sw + b]
                        h[n, f, i, j], dh_dz[n, f, i, j] = _act(z, activation)
                        for k in range(n_out):  # a coupled weight is stored as FEM size x the shared weight
                            w = out_w[r][f, k] / (rows * cols) if coupled else out_w[r][f, i, j, k]
                            net[n, k] += w * h[n, f, i, j]
        fems.append(h)
        dfems.append(dh_dz)
    y = 1.0 / (1.0 + np.exp(-net))
    if loss == "squared":
        dnet = (y - target) * y * (1.0 - y) / n_sets
    else:
        dnet = (y - target) / n_sets
    grads = {"out_bias": dnet.sum(axis=0), "fwm": [], "hidden_bias": [], "out_weight": []}
    for r, reg in enumerate(regions):
        h, dh_dz = fems[r], dfems[r]
        g_fwm, g_hb, g_out = np.zeros_like(fwm[r]), np.zeros_like(hbias[r]), np.zeros_like(out_w[r])
        for n in range(n_sets):
            for f in range(h.shape[1]):
                for i in range(h.shape[2]):
                    for j in range(h.shape[3]):
                        dh = 0.0
                        for k in range(n_out):
                            if coupled:
                                g_out[f, k] += dnet[n, k] * h[n, f, i, j] / h[0, 0].size
                                dh += dnet[n, k] * out_w[r][f, k] / h[0, 0].size
                            else:
                                g_out[f, i, j, k] += dnet[n, k] * h[n, f, i, j]
                                dh += dnet[n, k] * out_w[r][f, i, j, k]
                        dz = dh * dh_dz[n, f, i, j]
                        g_hb[f] += dz
                        for a in range(ph):
                            for b in range(pw):
                                g_fwm[f, a, b] += dz * x[n, reg.row0 + i * sh + a, reg.col0 + j * sw + b]
        grads["fwm"].append(g_fwm)
        grads["hidden_bias"].append(g_hb)
        grads["out_weight"].append(g_out)
    return y, fems, grads


CASES = {
    # two overlapping regions, rectangular patch moving 2 rows / 1 column, different feature counts
    "two-overlapping-regions": dict(regions=(Region(0, 0, 7, 8), Region(3, 3, 6, 7)), features=(2, 1),
                                    patch=(3, 2), stride=(2, 1)),
    # one region over the whole image, patch moving 1 pixel (maximum overlap, as in the paper)
    "one-region-max-overlap": dict(regions=(Region(0, 0, 9, 10),), features=(3,), patch=(4, 4), stride=(1, 1)),
    # non-overlapping patches (overlap 0) in a region whose size is not a multiple of the patch
    "no-overlap-partial-positions": dict(regions=(Region(1, 0, 8, 10), Region(0, 2, 5, 5)), features=(1, 2),
                                         patch=(3, 3), stride=(3, 3)),
}


@pytest.mark.parametrize("coupled", [False, True], ids=["uncoupled", "coupled"])
@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("activation,loss", [("sigmoid", "squared"), ("relu", "cross_entropy")])
def test_forward_and_gradients_match_oracle(case, coupled, activation, loss):
    cfg = CASES[case]
    rng = np.random.default_rng(7)
    n_sets, n_out = 3, 4
    x = (rng.random((n_sets, 9, 10)) < 0.4).astype(np.float64)
    target = np.full((n_sets, n_out), 0.1)
    target[np.arange(n_sets), rng.integers(0, n_out, n_sets)] = 0.9
    net = RFNN(cfg["regions"], cfg["features"], cfg["patch"], cfg["stride"], n_out, coupled, activation,
               init_scale=2.0, generator=torch.Generator().manual_seed(3), dtype=torch.float64)
    with torch.no_grad():  # non-zero biases (positive: no dead ReLU feature), so their gradients are exercised
        for b in net.hidden_bias:
            b.copy_(torch.as_tensor(rng.uniform(0.1, 0.6, b.shape)))
        net.out_bias.copy_(torch.as_tensor(rng.normal(0, 0.5, n_out)))
    xt, tt = torch.as_tensor(x), torch.as_tensor(target)
    out = net(xt)
    output_loss(out, tt, loss).backward()

    params = [[p.detach().numpy() for p in plist] for plist in (net.fwm, net.hidden_bias, net.out_weight)]
    y, fems, grads = oracle(x, target, cfg["regions"], *params, net.out_bias.detach().numpy(),
                            cfg["patch"], cfg["stride"], coupled, activation, loss)

    np.testing.assert_allclose(torch.sigmoid(out).detach().numpy(), y, rtol=1e-12)
    for got, want in zip(net.fems(xt), fems):
        np.testing.assert_allclose(got.detach().numpy(), want, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(net.out_bias.grad.numpy(), grads["out_bias"], rtol=1e-10, atol=1e-15)
    for name in ("fwm", "hidden_bias", "out_weight"):
        for p, want in zip(getattr(net, name), grads[name]):
            assert np.abs(want).max() > 1e-6, f"{name}: the oracle gradient should not vanish in this case"
            np.testing.assert_allclose(p.grad.numpy(), want, rtol=1e-10, atol=1e-14, err_msg=name)
