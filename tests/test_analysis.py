"""Fig. 4 / 5 tools on synthetic data with known answers, and the command end to end on a tiny checkpoint."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import torch

from ftnet.analysis import ReestablishNet, integrated_gradients, linear_probe_accuracy, train_reestablish
from ftnet.models import Adaptor

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def test_probe_separates_clusters_and_not_noise():
    g = torch.Generator().manual_seed(0)
    labels = torch.tensor([0, 1, 1, 2, 2, 3, 3, 4, 4])
    centres = torch.randn(5, 8, generator=g) * 10
    lat = centres[labels].unsqueeze(1) + 0.1 * torch.randn(9, 40, 8, generator=g)
    assert linear_probe_accuracy(lat, labels) == 1.0
    noise = torch.randn(9, 40, 8, generator=g)
    assert linear_probe_accuracy(noise, labels) < 0.6


def test_integrated_gradients_completeness():
    """IG's attributions sum to f(x) - f(baseline) (the completeness axiom), here within 2 %."""
    torch.manual_seed(0)
    ada = Adaptor(30, 49)
    x = torch.randn(3, 30, 49)
    ig = integrated_gradients(ada, x, steps=64)
    assert ig.shape == (3, 30)
    with torch.no_grad():
        delta = ada(x).sum(dim=1) - ada(torch.zeros_like(x)).sum(dim=1)
    assert torch.allclose(ig.sum(dim=1), delta, rtol=0.02, atol=1e-3)


def test_reestablish_net_learns_mean_and_std():
    g = torch.Generator().manual_seed(1)
    e = torch.randn(2000, 8, generator=g)
    y = torch.cat([2.0 * e[:, :1] + 0.1 * torch.randn(2000, 1, generator=g),
                   0.5 + 0.05 * torch.randn(2000, 1, generator=g)], dim=1)
    net = train_reestablish(e.view(1, 2000, 8), y.view(1, 2000, 2), epochs=600)
    assert isinstance(net, ReestablishNet)
    with torch.no_grad():
        mean, std = net(e)
    assert (mean[:, 0] - 2.0 * e[:, 0]).abs().mean() < 0.1
    assert 0.05 < std[:, 0].median() < 0.2
    assert (mean[:, 1] - 0.5).abs().mean() < 0.03 and 0.02 < std[:, 1].median() < 0.1


def test_analysis_command(tmp_path):
    import train
    from ftnet import analysis

    logdir = tmp_path / "logs"
    train.main(["--task", "go1_ft", "--num_envs", "4", "--max_iterations", "1", "--device", "cpu",
                "--adaptor_iterations", "0", "--logdir", str(logdir)])
    out = analysis.main(["--task", "go1_ft", "--logdir", str(logdir), "--device", "cpu", "--steps", "60",
                         "--onset_s", "0.4", "--out", str(tmp_path / "fig")])
    for name in ("fig4_tsne.png", "fig5b_alpha.png", "fig5c_attribution.png", "analysis.json"):
        assert (tmp_path / "fig" / name).is_file()
    assert 0.0 <= out["probe_accuracy"] <= 1.0
    assert json.loads((tmp_path / "fig" / "analysis.json").read_text())["scenarios"][0] == "normal"
