"""PPO without host synchronisation in the update: rsl-rl's algorithm, same losses, one sync per iteration.

rsl-rl 5.5's ``PPO.update`` synchronises the host with the GPU several times per mini-batch: the adaptive
learning rate compares the mean KL with ``desired_kl`` in Python (``kl_mean > 2 * desired_kl``) and writes a float
into the optimiser, and each loss is read with ``.item()``. With 5 epochs x 4 mini-batches that is ~100 stalls per
iteration, each leaving the GPU idle while Python issues the next kernels (measured on an H100:
``docs/benchmarks.md``). :class:`SyncFreePPO` keeps the learning rate as a 0-dim device tensor that Adam reads in
place, applies the same adaptive rule with ``torch.where``, and accumulates the losses on the device; it reads
them once, at the end of the update.

The rule (rsl-rl's, legged_gym's): with KL the mean KL divergence between the rollout's and the current action
distributions of a mini-batch,

    lr <- max(1e-5, lr / 1.5)   if KL > 2 desired_kl,
    lr <- min(1e-2, lr * 1.5)   if 0 < KL < desired_kl / 2,

applied before that mini-batch's gradient step. The surrogate, clipped value and entropy losses are rsl-rl's.
Multi-GPU training, recurrent models, RND and symmetry use rsl-rl's own update unchanged.
"""

from __future__ import annotations

from itertools import chain

import torch
import torch.nn as nn

from rsl_rl.algorithms import PPO


class SyncFreePPO(PPO):
    """rsl-rl PPO whose update issues no host synchronisation until its losses are returned."""

    def __init__(self, actor, critic, storage, **kwargs) -> None:
        super().__init__(actor, critic, storage, **kwargs)
        # Adam that reads its learning rate from a device tensor; fused kernels on CUDA (they accept a tensor lr,
        # the default foreach kernels do not)
        self._lr = torch.tensor(float(self.learning_rate), device=self.device)
        fused = torch.device(self.device).type == "cuda"
        self.optimizer = torch.optim.Adam(chain(self.actor.parameters(), self.critic.parameters()), lr=self._lr,
                                          fused=fused)

    @property
    def _sync_free(self) -> bool:
        return not (self.is_multi_gpu or self.rnd or self.symmetry or self.actor.is_recurrent
                    or self.critic.is_recurrent or self.normalize_advantage_per_mini_batch)

    @property
    def learning_rate(self) -> float | torch.Tensor:
        """The current learning rate (a 0-dim tensor once the optimiser exists; rsl-rl's logger reads it once per
        iteration)."""
        return getattr(self, "_lr", self._initial_lr)

    @learning_rate.setter
    def learning_rate(self, value) -> None:
        if hasattr(self, "_lr"):
            self._lr.fill_(float(value))
        else:
            self._initial_lr = float(value)

    def _adapt_learning_rate(self, kl_mean: torch.Tensor) -> None:
        lr = self._lr
        lower = torch.clamp(lr / 1.5, min=1e-5)
        higher = torch.clamp(lr * 1.5, max=1e-2)
        new = torch.where(kl_mean > 2.0 * self.desired_kl, lower,
                          torch.where((kl_mean < 0.5 * self.desired_kl) & (kl_mean > 0.0), higher, lr))
        lr.copy_(new)

    def update(self) -> dict[str, float]:
        if not self._sync_free:
            losses = super().update()
            self._rebind_lr()
            return losses
        totals = torch.zeros(3, device=self.device)  # value, surrogate, entropy
        count = 0
        adaptive = self.desired_kl is not None and self.schedule == "adaptive"
        for batch in self.storage.mini_batch_generator(self.num_mini_batches, self.num_learning_epochs):
            with torch.amp.autocast(device_type=torch.device(self.device).type, enabled=self.use_mixed_precision,
                                    dtype=torch.bfloat16):
                self.actor(batch.observations, stochastic_output=True)
                log_prob = self.actor.get_output_log_prob(batch.actions)
                values = self.critic(batch.observations)
                entropy = self.actor.output_entropy
                if adaptive:
                    with torch.no_grad():
                        kl = self.actor.get_kl_divergence(batch.old_distribution_params,
                                                          self.actor.output_distribution_params)
                        self._adapt_learning_rate(kl.mean())
                advantages = torch.squeeze(batch.advantages)
                ratio = torch.exp(log_prob - torch.squeeze(batch.old_actions_log_prob))
                surrogate_loss = torch.max(-advantages * ratio, -advantages * torch.clamp(
                    ratio, 1.0 - self.clip_param, 1.0 + self.clip_param)).mean()
                if self.use_clipped_value_loss:
                    clipped = batch.values + (values - batch.values).clamp(-self.clip_param, self.clip_param)
                    value_loss = torch.max((values - batch.returns).pow(2), (clipped - batch.returns).pow(2)).mean()
                else:
                    value_loss = (batch.returns - values).pow(2).mean()
                entropy_mean = entropy.mean()
                loss = surrogate_loss + self.value_loss_coef * value_loss - self.entropy_coef * entropy_mean
            self.optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(self.actor.parameters(), self.max_grad_norm)
            nn.utils.clip_grad_norm_(self.critic.parameters(), self.max_grad_norm)
            self.optimizer.step()
            totals += torch.stack([value_loss, surrogate_loss, entropy_mean]).detach().float()
            count += 1
        obs = self.storage.observations.flatten(0, 1)
        self.actor.update_normalization(obs)
        self.critic.update_normalization(obs)
        self.storage.clear()
        value, surrogate, entropy = (totals / count).tolist()  # the update's one host synchronisation
        return {"value": value, "surrogate": surrogate, "entropy": entropy}

    def _rebind_lr(self) -> None:
        """Make every parameter group read ``self._lr`` again (after rsl-rl's update or a checkpoint load wrote a
        float or a fresh tensor into it)."""
        current = self.optimizer.param_groups[0]["lr"]
        self._lr.fill_(float(current))
        for group in self.optimizer.param_groups:
            group["lr"] = self._lr

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        result = super().load(loaded_dict, load_cfg, strict)
        self._rebind_lr()
        return result
