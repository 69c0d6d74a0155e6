"""Fig. 4 / 5 tools on synthetic data with known answers, and the command end to end on a tiny checkpoint."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import torch

from ftnet.evaluation.analysis import ReestablishNet, integrated_gradients, linear_probe_accuracy, train_reestablish
from ftnet.learning.models import Adaptor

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
    from ftnet.evaluation import analysis

    logdir = tmp_path / "logs"
    train.main(["--task", "go1_ft", "--num_envs", "4", "--max_iterations", "1", "--device", "cpu",
                "--adaptor_iterations", "0", "--logdir", str(logdir)])
    out = analysis.main(["--task", "go1_ft", "--logdir", str(logdir), "--device", "cpu", "--steps", "60",
                         "--onset_s", "0.4", "--trials", "8", "--out", str(tmp_path / "fig")])
    for name in ("fig4_tsne.png", "fig5b_alpha.png", "fig5c_attribution.png", "analysis.json"):
        assert (tmp_path / "fig" / name).is_file()
    assert 0.0 <= out["probe_accuracy"] <= 1.0
    saved = json.loads((tmp_path / "fig" / "analysis.json").read_text())
    assert saved["scenarios"][0] == "normal"
    ident = saved["leg_identification"]
    assert ident["trials"] == 8 and ident["scored_trials"] == 4 and set(ident["e_phi"]) == set(ident["e_theta"]) == {
        "before", "0.0-0.25", "0.25-0.5", "0.5-1.0", "1.0-end", "per_leg", "named_as"}


def test_identification_accuracy_by_time_since_onset():
    """Synthetic latents, 8 trials (2 per leg), 100 steps of 0.02 s, onset at step 50: the latent is the 'normal'
    code (0) before the onset and for the first 0.5 s after it, then the failed leg's code (1 + leg) on one axis
    each, with small noise. Before the onset the probe names 'normal' (1.0); in the first 0.5 s after it the latent
    still says normal while the label is the leg (0.0); from 0.5 s on the leg (1.0), every leg."""
    from ftnet.evaluation.analysis import identification_accuracy

    g = torch.Generator().manual_seed(0)
    t, n = 100, 8
    since = ((torch.arange(t).view(-1, 1) - 50).float() * 0.02).expand(t, n)
    legs = torch.arange(n) % 4
    labels = torch.where(since >= 0, 1 + legs.view(1, -1), 0)
    code = torch.where(since >= 0.5, 1 + legs.view(1, -1), 0)
    latents = torch.nn.functional.one_hot(code, 5).float() * 3.0 + 0.05 * torch.randn(t, n, 5, generator=g)
    valid = torch.ones(t, n, dtype=torch.bool)
    valid[:10] = False  # left out, as the start transient is
    test = (torch.arange(n) // 4) % 2 == 1
    acc = identification_accuracy(latents, labels, since, valid, test, bins_s=(0.0, 0.25, 0.5))
    assert acc["before"] == 1.0 and acc["0.0-0.25"] == 0.0 and acc["0.25-0.5"] == 0.0 and acc["0.5-end"] == 1.0
    assert acc["per_leg"] == {"FR": 1.0, "FL": 1.0, "RR": 1.0, "RL": 1.0}
    assert acc["named_as"]["RR"] == {"normal": 0.0, "FR": 0.0, "FL": 0.0, "RR": 1.0, "RL": 0.0}
    # the scored FL trials' latents reading as FR's from 0.5 s on: FL is named FR, and FR stays right
    fl = ((legs == 1) & test).view(1, -1) & (since >= 0.5)
    swapped = torch.where(fl.unsqueeze(-1), torch.nn.functional.one_hot(torch.tensor(1), 5).float() * 3.0, latents)
    acc = identification_accuracy(swapped, labels, since, valid, test, bins_s=(0.0, 0.25, 0.5))
    assert acc["per_leg"]["FL"] == 0.0 and acc["named_as"]["FL"]["FR"] == 1.0 and acc["per_leg"]["FR"] == 1.0


def test_a_delayed_latent_is_the_value_lag_steps_ago():
    """scripts/adaptor/latent_noise.py --delays: lag 2 over the values 0, 1, 2, 3, 4 gives 0, 0, 0, 1, 2 (the first value
    until two steps have passed); lag 0 gives each value at once."""
    from conftest import load_script

    delayed = load_script("adaptor/latent_noise").delayed
    late = delayed(lambda x: x, 2)
    assert [late(x) for x in range(5)] == [0, 0, 0, 1, 2]
    now = delayed(lambda x: x, 0)
    assert [now(x) for x in range(3)] == [0, 1, 2]


def test_a_shrunk_latent_moves_part_of_the_way_from_the_first():
    """beta 0.5 from a first value of 2: the values 2, 4, 10 read as 2, 3, 6; beta 1 leaves them as they are."""
    from conftest import load_script

    shrunk = load_script("adaptor/latent_noise").shrunk
    half = shrunk(lambda x: torch.tensor(float(x)), 0.5)
    assert [half(x).item() for x in (2, 4, 10)] == [2.0, 3.0, 6.0]
    whole = shrunk(lambda x: torch.tensor(float(x)), 1.0)
    assert [whole(x).item() for x in (2, 4, 10)] == [2.0, 4.0, 10.0]


def test_the_share_of_a_move_one_latent_follows():
    """scripts/adaptor/adaptor_gap.py's ``follow``: d_theta = (2, 0) and d_phi = (1, 1) give beta = <(1, 1), (2, 0)> /
    ||(2, 0)||^2 = 2 / 4 = 0.5 and cosine 2 / sqrt(2 * 4) = 0.707; d_phi = 0.75 d_theta gives 0.75 and 1; entries off the
    mask (and NaN ones) do not count; an empty mask gives None."""
    from conftest import load_script

    followed = load_script("adaptor/adaptor_gap").shift_followed
    d_theta = torch.tensor([[2.0, 0.0], [2.0, 0.0], [5.0, 5.0], [float("nan"), 0.0]])
    d_phi = torch.tensor([[1.0, 1.0], [1.5, 0.0], [-9.0, 9.0], [1.0, 1.0]])
    half = followed(d_phi, d_theta, torch.tensor([True, False, False, True]))
    assert half["beta"] == pytest.approx(0.5) and half["cosine"] == pytest.approx(2 ** -0.5)
    most = followed(d_phi, d_theta, torch.tensor([False, True, False, False]))
    assert most["beta"] == pytest.approx(0.75) and most["cosine"] == pytest.approx(1.0)
    both = followed(d_phi, d_theta, torch.tensor([True, True, False, False]))  # (2 + 3) / (4 + 4)
    assert both["beta"] == pytest.approx(5 / 8)
    assert followed(d_phi, d_theta, torch.zeros(4, dtype=torch.bool)) == {"beta": None, "cosine": None}
