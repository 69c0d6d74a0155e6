"""Timing helpers of the benchmarks: a device's synchronisation, its memory in use, a rate, a timed wrapper, and a
VecEnv with no physics (for timing rsl-rl's loop alone)."""

from __future__ import annotations

import time

import torch


def sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def gpu_mem_gb(device: str) -> float | None:
    if not device.startswith("cuda"):
        return None
    free, total = torch.cuda.mem_get_info()
    return (total - free) / 1e9


def rate(fn, n: int, num_envs: int, device: str) -> float:
    sync(device)
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    sync(device)
    return n * num_envs / (time.perf_counter() - t0)


def timed(fn, spent: dict, key: str, device: str):
    def timed(*args, **kwargs):
        sync(device)
        t0 = time.perf_counter()
        result = fn(*args, **kwargs)
        sync(device)
        spent[key] += time.perf_counter() - t0
        return result

    return timed


class TrivialEnv:
    """A VecEnv with no physics (random observations, rewards and rare dones) for timing rsl-rl's PPO loop alone."""

    def __init__(self, num_envs: int, device: str) -> None:
        from ftnet.envs.layout import CRITIC_DIM, POLICY_DIM

        self.num_envs, self.num_actions, self.device = num_envs, 12, device
        self.max_episode_length = 1200
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long, device=device)
        self.cfg = {}
        self._dims = {"policy": POLICY_DIM, "critic": CRITIC_DIM}

    def get_observations(self):
        from tensordict import TensorDict

        return TensorDict({k: torch.randn(self.num_envs, d, device=self.device) for k, d in self._dims.items()},
                          batch_size=[self.num_envs], device=self.device)

    def step(self, actions):
        dones = torch.rand(self.num_envs, device=self.device) < 1.0 / 1200
        extras = {"time_outs": torch.zeros_like(dones), "log": {}}
        return self.get_observations(), torch.randn(self.num_envs, device=self.device), dones, extras
