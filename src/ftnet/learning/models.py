"""FT-Net's networks (paper Sec. III, IV; Fig. 2).

* E_theta, :class:`PrivilegedEncoder`: MLP [256, 128, 8] mapping mu (211) to e_theta in R^8.
* E_phi, :class:`Adaptor`: a 1D CNN over the last N = 30 observations o_{t-1} ... o_{t-N} (49 each) giving
  e_phi in R^8 (Eq. 10): a per-step projection to 32 channels, then convolutions [32, 32, 9, 2] and
  [32, 32, 5, 1] x 2 (in, out, kernel, stride), flattened to R^8.
* pi, :class:`FTNetActor`: MLP [512, 256, 128, 12] on [o_t, e], an rsl-rl ``MLPModel`` whose latent adds e from
  E_theta (training, "encoder") or E_phi (deployment, "adaptor"), or a per-sample mix of both.
* :class:`DeployPolicy`: E_phi and pi together, (history, o_t) -> actions, for TorchScript and ONNX export.
* :class:`SyncFreeGaussian`: rsl-rl's Gaussian action distribution, sampled without a host synchronisation.
"""

from __future__ import annotations

import copy

import torch
import torch.nn as nn
from tensordict import TensorDict

from rsl_rl.models import MLPModel
from rsl_rl.modules.distribution import GaussianDistribution


class SyncFreeGaussian(GaussianDistribution):
    """rsl-rl's ``GaussianDistribution``, its actions drawn as ``mean + std * N(0, 1)``.

    ``Normal.sample`` is ``torch.normal(mean, std)``, whose ATen kernel first checks ``std >= 0`` by reading
    ``std.min()`` on the host: a device synchronisation at every policy step of a rollout, and an error inside a
    CUDA graph (it stopped GraphPPO's capture on an H200). ``torch.normal`` itself draws ``normal_(0, 1)`` into a
    tensor shaped like the mean and then multiplies by std and adds the mean, so this draws the same numbers from
    the same random stream and returns the same actions, bit for bit (tests/test_ftnet_learning.py), without the check
    (std is clamped positive by the parent class)."""

    def sample(self) -> torch.Tensor:
        d = self._distribution
        with torch.no_grad():
            return torch.randn_like(d.loc).mul_(d.scale).add_(d.loc)


def _mlp(in_dim: int, hidden: tuple[int, ...], out_dim: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for h in hidden:
        layers += [nn.Linear(in_dim, h), nn.ELU()]
        in_dim = h
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


class PrivilegedEncoder(nn.Module):
    """E_theta: mu (B, 211) -> e_theta (B, 8)."""

    def __init__(self, mu_dim: int, latent_dim: int = 8, hidden_dims: tuple[int, ...] = (256, 128)) -> None:
        super().__init__()
        self.net = _mlp(mu_dim, tuple(hidden_dims), latent_dim)

    def forward(self, mu: torch.Tensor) -> torch.Tensor:
        return self.net(mu)


class Adaptor(nn.Module):
    """E_phi (Eq. 10): history (B, N, 49), row 0 = o_{t-1}, -> e_phi (B, 8).

    Per step: Linear(49, 32) + ELU; over time: Conv1d(32, 32, 9, stride 2), Conv1d(32, 32, 5), Conv1d(32, 32, 5),
    each + ELU; then flatten and Linear to the latent. For N = 30 the time axis shrinks 30 -> 11 -> 7 -> 3.
    """

    def __init__(self, history_length: int, obs_dim: int, latent_dim: int = 8, channels: int = 32) -> None:
        super().__init__()
        self.history_length, self.obs_dim = history_length, obs_dim
        self.project = nn.Sequential(nn.Linear(obs_dim, channels), nn.ELU())
        self.conv = nn.Sequential(
            nn.Conv1d(channels, channels, kernel_size=9, stride=2), nn.ELU(),
            nn.Conv1d(channels, channels, kernel_size=5, stride=1), nn.ELU(),
            nn.Conv1d(channels, channels, kernel_size=5, stride=1), nn.ELU(),
        )
        length = history_length
        for k, s in ((9, 2), (5, 1), (5, 1)):
            length = (length - k) // s + 1
        if length < 1:
            raise ValueError(f"history of {history_length} steps is too short for the adaptor's convolutions")
        self.head = nn.Linear(channels * length, latent_dim)

    def forward(self, history: torch.Tensor) -> torch.Tensor:
        x = self.project(history)  # (B, N, C)
        x = self.conv(x.transpose(1, 2))  # (B, C, L)
        return self.head(x.flatten(1))


class FTNetActor(MLPModel):
    """pi(o_t, e) with E_theta and E_phi inside; reads the ``privileged`` and ``history`` groups itself.

    ``latent_source`` picks e: "encoder" (E_theta(mu)), "adaptor" (E_phi(history)) or "mix" (per sample, E_phi
    with probability ``adaptor_prob``). PPO's gradients reach pi and E_theta; E_phi is trained by regression
    (:class:`ftnet.learning.runner.FTNetPPO`).
    """

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        hidden_dims: tuple[int, ...] | list[int] = (512, 256, 128),
        activation: str = "elu",
        obs_normalization: bool = False,
        distribution_cfg: dict | None = None,
        latent_dim: int = 8,
        encoder_hidden_dims: tuple[int, ...] | list[int] = (256, 128),
        privileged_group: str = "privileged",
        history_group: str = "history",
        latent_source: str = "encoder",
    ) -> None:
        object.__setattr__(self, "latent_dim", latent_dim)  # read by _get_latent_dim inside MLPModel.__init__
        super().__init__(obs, obs_groups, obs_set, output_dim, hidden_dims, activation, obs_normalization,
                         distribution_cfg)
        self.privileged_group, self.history_group = privileged_group, history_group
        self.encoder = PrivilegedEncoder(obs[privileged_group].shape[-1], latent_dim, tuple(encoder_hidden_dims))
        n, d = obs[history_group].shape[-2:]
        self.adaptor = Adaptor(n, d, latent_dim)
        self.latent_source = latent_source
        self.adaptor_prob = 0.0

    def _get_latent_dim(self) -> int:
        return self.obs_dim + self.latent_dim

    def encoder_latent(self, obs: TensorDict) -> torch.Tensor:
        return self.encoder(obs[self.privileged_group])

    def adaptor_latent(self, obs: TensorDict) -> torch.Tensor:
        return self.adaptor(obs[self.history_group])

    def latent(self, obs: TensorDict) -> torch.Tensor:
        """e fed to the policy, by ``latent_source``."""
        if self.latent_source == "encoder":
            return self.encoder_latent(obs)
        if self.latent_source == "adaptor":
            return self.adaptor_latent(obs)
        if self.latent_source == "mix":
            e_theta, e_phi = self.encoder_latent(obs), self.adaptor_latent(obs).detach()
            use = torch.rand(e_theta.shape[0], 1, device=e_theta.device) < self.adaptor_prob
            return torch.where(use, e_phi, e_theta)
        raise ValueError(f"unknown latent_source {self.latent_source!r}")

    def get_latent(self, obs: TensorDict, masks=None, hidden_state=None) -> torch.Tensor:
        o = super().get_latent(obs, masks, hidden_state)
        return torch.cat([o, self.latent(obs)], dim=-1)

    def action_mean(self, obs: TensorDict, e: torch.Tensor) -> torch.Tensor:
        """pi's deterministic action for o_t and a given latent ``e`` (B, latent_dim)."""
        out = self.mlp(torch.cat([super().get_latent(obs), e], dim=-1))
        return self.distribution.deterministic_output(out) if self.distribution is not None else out


class ActorHead(nn.Module):
    """pi alone, deterministic: (o_t (B, 49), e (B, 8)) -> actions (B, 12)."""

    def __init__(self, actor: FTNetActor) -> None:
        super().__init__()
        self.obs_normalizer = copy.deepcopy(actor.obs_normalizer)
        self.mlp = copy.deepcopy(actor.mlp)
        self.head = actor.distribution.as_deterministic_output_module() if actor.distribution else nn.Identity()

    def forward(self, obs: torch.Tensor, latent: torch.Tensor) -> torch.Tensor:
        return self.head(self.mlp(torch.cat([self.obs_normalizer(obs), latent], dim=-1)))


class DeployPolicy(nn.Module):
    """E_phi + pi, deterministic: (history (B, N, 49), o_t (B, 49)) -> actions (B, 12). Exportable; its parts
    ``adaptor`` and ``actor`` can run at different rates (the paper's multi-threaded deployment)."""

    def __init__(self, actor: FTNetActor) -> None:
        super().__init__()
        self.adaptor = copy.deepcopy(actor.adaptor)
        self.actor = ActorHead(actor)

    def forward(self, history: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
        return self.actor(obs, self.adaptor(history))
