"""PPO whose mini-batch step is one CUDA graph: rsl-rl's algorithm and losses, a fraction of the kernel launches.

Measured on an H100 (``docs/benchmarks.md``): rsl-rl 5.5's ``PPO.update`` costs ~250 ms per iteration at 4096 and
at 8192 worlds alike, 5 epochs x 4 mini-batches of a 512-256-128 actor and critic whose arithmetic takes a few
milliseconds. The time goes to the host issuing several hundred small kernels per mini-batch (forward, backward,
gradient clipping, Adam) and to the stalls where it reads the adaptive learning rate and the losses. Removing the
stalls alone did not pay (measured, commit 80bef7e). :class:`GraphPPO` records one mini-batch step (gather of the
mini-batch from the rollout storage, forward, the adaptive learning rate, backward, clipping, Adam) once as a CUDA
graph and replays it for every mini-batch: one launch per mini-batch, one host synchronisation per update.

The algorithm is rsl-rl's (legged_gym's), unchanged:

* the mini-batches: one random permutation of the 24 x N samples per update, cut into ``num_mini_batches`` slices,
  the same slices in every epoch (rsl-rl's ``mini_batch_generator``);
* the adaptive learning rate, with KL the mean KL divergence between the rollout's and the current action
  distributions of the mini-batch, applied before that mini-batch's gradient step::

      lr <- max(1e-5, lr / 1.5)   if KL > 2 desired_kl,
      lr <- min(1e-2, lr * 1.5)   if 0 < KL < desired_kl / 2;

* the clipped surrogate, the clipped value loss, the entropy bonus, gradient-norm clipping and Adam.

The learning rate is a 0-dim device tensor that the graph updates and Adam reads in place (``learning_rate``
returns it; rsl-rl's logger reads it once per iteration). On the CPU, or where a feature needs rsl-rl's own update
(multi-GPU, recurrent models, RND, symmetry, per-mini-batch advantage normalisation, mixed precision), the same
step runs eagerly or rsl-rl's update runs unchanged. Tested: the same losses, parameters and learning rate as
rsl-rl's ``PPO`` on a fixed rollout (``tests/test_ppo.py``).
"""

from __future__ import annotations

from itertools import chain

import torch
import torch.nn as nn

from rsl_rl.algorithms import PPO
from rsl_rl.modules.normalization import EmpiricalNormalization

from ftnet.capture import GraphCaptureError, cuda_graph_capture, failure_text


class GraphPPO(PPO):
    """rsl-rl PPO with the mini-batch step recorded once as a CUDA graph (eager on the CPU)."""

    def __init__(self, actor, critic, storage, *, cuda_graph: bool = False, capture_error_mode: str = "global",
                 **kwargs) -> None:
        super().__init__(actor, critic, storage, **kwargs)
        self.capture_error_mode = capture_error_mode  # TrainCfg.cuda_graph_capture_mode
        # our step (``_step``) instead of rsl-rl's update: recorded as a CUDA graph on CUDA, eager on the CPU
        self.own_step = bool(cuda_graph and self._own_update)
        self.use_cuda_graph = self.own_step and torch.device(self.device).type == "cuda"
        self._graph: torch.cuda.CUDAGraph | None = None
        self._flat: dict | None = None
        if self.own_step:
            self._lr = torch.tensor(float(self.learning_rate), device=self.device)
            # Adam reading its learning rate from the device tensor; fused and graph-safe ("capturable") on CUDA
            self.optimizer = torch.optim.Adam(chain(self.actor.parameters(), self.critic.parameters()), lr=self._lr,
                                              fused=self.use_cuda_graph, capturable=self.use_cuda_graph)

    # --- the learning rate as a device tensor ----------------------------------------------------------------------
    @property
    def learning_rate(self) -> float | torch.Tensor:
        """The current learning rate: a 0-dim device tensor with our step, else rsl-rl's float."""
        return self.__dict__.get("_lr", self.__dict__.get("_lr_value"))

    @learning_rate.setter
    def learning_rate(self, value) -> None:
        if "_lr" in self.__dict__:
            self._lr.fill_(float(value))
        else:
            self._lr_value = float(value)

    def _adapt_learning_rate(self, kl_mean: torch.Tensor) -> None:
        """rsl-rl's adaptive rule (module docstring), in place on the device."""
        lr = self._lr
        lower = torch.clamp(lr / 1.5, min=1e-5)
        higher = torch.clamp(lr * 1.5, max=1e-2)
        new = torch.where(kl_mean > 2.0 * self.desired_kl, lower,
                          torch.where((kl_mean < 0.5 * self.desired_kl) & (kl_mean > 0.0), higher, lr))
        lr.copy_(new)

    def _rebind_lr(self) -> None:
        """Make every parameter group read ``self._lr`` again (after rsl-rl's update or a checkpoint load wrote a
        float or a fresh tensor into it)."""
        current = self.optimizer.param_groups[0]["lr"]
        self._lr.fill_(float(current))
        for group in self.optimizer.param_groups:
            group["lr"] = self._lr

    def save(self) -> dict:
        saved = super().save()
        if self.own_step:  # a plain float in the checkpoint: it loads into rsl-rl's PPO as well
            for group in saved["optimizer_state_dict"]["param_groups"]:
                group["lr"] = float(group["lr"])
        return saved

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        result = super().load(loaded_dict, load_cfg, strict)
        if self.own_step:
            for group in self.optimizer.param_groups:  # a checkpoint of rsl-rl's PPO carries its own options
                group.update(fused=self.use_cuda_graph, capturable=self.use_cuda_graph)
            for state in self.optimizer.state.values():
                if "step" in state:
                    state["step"] = torch.as_tensor(state["step"], dtype=torch.float32,
                                                    device=self.device if self.use_cuda_graph else "cpu")
            self._rebind_lr()
        return result

    # --- the update ------------------------------------------------------------------------------------------------
    @property
    def _own_update(self) -> bool:
        return not (self.is_multi_gpu or self.rnd or self.symmetry or self.actor.is_recurrent
                    or self.critic.is_recurrent or self.normalize_advantage_per_mini_batch
                    or self.use_mixed_precision)

    def _bind_storage(self) -> None:
        """Flat views of the rollout storage that the step gathers from. rsl-rl writes every buffer in place
        except the advantages (``compute_returns`` assigns a new tensor), which are copied into a buffer of ours."""
        st = self.storage
        n = st.num_envs * st.num_transitions_per_env
        mb = n // self.num_mini_batches
        # only the groups the models read in the update (rsl-rl gathers every group, the 30 x 49 history too)
        groups = set(self.actor.obs_groups) | set(self.critic.obs_groups)
        if getattr(self.actor, "privileged_group", None):  # FT-Net's actor: E_theta(mu) in the update
            groups.add(self.actor.privileged_group)
        groups |= self._extra_groups()
        self._flat = {
            "obs": {k: v.flatten(0, 1) for k, v in st.observations.items() if k in groups},
            "actions": st.actions.flatten(0, 1),
            "values": st.values.flatten(0, 1),
            "returns": st.returns.flatten(0, 1),
            "old_log_prob": st.actions_log_prob.flatten(0, 1),
            "old_params": tuple(p.flatten(0, 1) for p in st.distribution_params),
            "advantages": torch.zeros_like(st.values.flatten(0, 1)),
        }
        self._idx = torch.zeros(mb, dtype=torch.long, device=self.device)
        # value, surrogate, entropy (and a subclass's regulariser): summed over mini-batches
        self._totals = torch.zeros(3 + self._regularized, device=self.device)

    # --- a subclass's extra loss term ----------------------------------------------------------------------------
    _regularized = False
    """True where a subclass adds :meth:`_regularizer` to every mini-batch's loss (logged as ``Loss/<name>``)."""
    _regularizer_name = "regularizer"

    def _regularizer(self, obs: dict) -> torch.Tensor:
        raise NotImplementedError

    def _extra_groups(self) -> set[str]:
        """Observation groups the regulariser reads besides the models' own."""
        return set()

    def _step(self) -> None:
        """One mini-batch step on the samples ``self._idx``: rsl-rl's losses, the adaptive rate, backward, clipping
        and Adam. No host synchronisation, no Python branch on device values (safe to record as a graph)."""
        f, idx = self._flat, self._idx
        obs = {k: v.index_select(0, idx) for k, v in f["obs"].items()}
        self.actor(obs, stochastic_output=True)  # sync-free sampling: ftnet.learning.models.SyncFreeGaussian
        log_prob = self.actor.get_output_log_prob(f["actions"].index_select(0, idx))
        values = self.critic(obs)
        entropy = self.actor.output_entropy.mean()
        if self.desired_kl is not None and self.schedule == "adaptive":
            with torch.no_grad():
                old = tuple(p.index_select(0, idx) for p in f["old_params"])
                kl = self.actor.get_kl_divergence(old, self.actor.output_distribution_params)
                self._adapt_learning_rate(kl.mean())
        advantages = f["advantages"].index_select(0, idx).squeeze(-1)
        ratio = torch.exp(log_prob - f["old_log_prob"].index_select(0, idx).squeeze(-1))
        surrogate_loss = torch.max(-advantages * ratio, -advantages * torch.clamp(
            ratio, 1.0 - self.clip_param, 1.0 + self.clip_param)).mean()
        old_values, returns = f["values"].index_select(0, idx), f["returns"].index_select(0, idx)
        if self.use_clipped_value_loss:
            clipped = old_values + (values - old_values).clamp(-self.clip_param, self.clip_param)
            value_loss = torch.max((values - returns).pow(2), (clipped - returns).pow(2)).mean()
        else:
            value_loss = (returns - values).pow(2).mean()
        loss = surrogate_loss + self.value_loss_coef * value_loss - self.entropy_coef * entropy
        terms = [value_loss, surrogate_loss, entropy]
        if self._regularized:
            extra = self._regularizer(obs)
            loss = loss + extra
            terms.append(extra)
        # gradients to None, as rsl-rl's update does: while recording, backward then allocates them from the
        # graph's private pool (PyTorch's recipe for capturing a whole training step)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.actor.parameters(), self.max_grad_norm)
        nn.utils.clip_grad_norm_(self.critic.parameters(), self.max_grad_norm)
        self.optimizer.step()
        self._totals += torch.stack(terms).detach()

    def _capture(self) -> None:
        """Record ``_step`` as a CUDA graph: warm up on a side stream (three steps on the first mini-batches,
        real updates of this iteration), then record (:func:`ftnet.capture.cuda_graph_capture`); the recording
        itself executes nothing."""
        side = torch.cuda.Stream(device=self.device)
        side.wait_stream(torch.cuda.current_stream(self.device))
        with torch.cuda.stream(side):
            for _ in range(3):
                if not self._next_mini_batch():  # fewer than three mini-batches in the update
                    break
                self._step()
        torch.cuda.current_stream(self.device).wait_stream(side)
        graph = torch.cuda.CUDAGraph()
        with cuda_graph_capture(graph, self.capture_error_mode):
            self._step()
        self._graph = graph

    def _next_mini_batch(self) -> bool:
        """Write the next mini-batch's sample indices into the step's static index buffer; False when done."""
        if self._cursor >= len(self._slices):
            return False
        self._idx.copy_(self._slices[self._cursor])
        self._cursor += 1
        return True

    def _begin_update(self) -> None:
        """This update's advantages into the step's buffer, rsl-rl's mini-batch permutation, totals cleared."""
        if self._flat is None:
            self._bind_storage()
        st = self.storage
        self._flat["advantages"].copy_(st.advantages.flatten(0, 1))
        n = st.num_envs * st.num_transitions_per_env
        mb = n // self.num_mini_batches
        perm = torch.randperm(self.num_mini_batches * mb, requires_grad=False, device=self.device)
        self._slices = [perm[i * mb:(i + 1) * mb] for i in range(self.num_mini_batches)] * self.num_learning_epochs
        self._cursor = 0
        self._totals.zero_()

    def update(self) -> dict[str, float]:
        if not self.own_step:
            return super().update()
        self._begin_update()
        st = self.storage
        if self.use_cuda_graph and self._graph is None:
            try:
                self._capture()
            except RuntimeError as e:
                # measured on an H100: after a failed capture torch's default CUDA generator stays in capture mode,
                # so the eager step (its action sampling) cannot run in this process either
                raise GraphCaptureError(
                    f"GraphPPO: the CUDA graph capture of the mini-batch step failed ({failure_text(e)}); a failed "
                    "capture leaves torch's CUDA generator unusable in this process: run with --no_cuda_graph "
                    "(python -m ftnet.perf.bench --cuda_graph_ppo probes the cause)") from e
        while self._next_mini_batch():
            if self._graph is not None:
                self._graph.replay()
            else:
                self._step()
        obs = st.observations.flatten(0, 1)
        self._update_normalization(obs)
        st.clear()
        count = self.num_learning_epochs * self.num_mini_batches
        means = (self._totals / count).tolist()  # the update's one host synchronisation
        out = {"value": means[0], "surrogate": means[1], "entropy": means[2]}
        if self._regularized:
            out[self._regularizer_name] = means[3]
        return out

    def _update_normalization(self, obs) -> None:
        """rsl-rl's normaliser update, keeping the tensors a recorded graph reads: ``EmpiricalNormalization``
        assigns a new ``_std`` each update; its values go back into the one the graph saw."""
        kept = [(m, m._std) for m in chain(self.actor.modules(), self.critic.modules())
                if isinstance(m, EmpiricalNormalization)]
        self.actor.update_normalization(obs)
        self.critic.update_normalization(obs)
        for m, std in kept:
            if m._std is not std:
                std.copy_(m._std)
                m._std = std
