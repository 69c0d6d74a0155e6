"""PPO alone: rsl-rl's loop (or GraphPPO) on a trivial env with no physics, and one fixed rollout of it that two PPO
implementations can be compared on (``ftnet.perf.checks``, tests/test_ppo.py)."""

from __future__ import annotations

import dataclasses
import time

import torch

from ftnet.perf.timing import TrivialEnv, sync


def bench_ppo_only(num_envs: int, device: str, iterations: int, cuda_graph_ppo: bool = False,
                   capture_mode: str = "global") -> float:
    """ms per rsl-rl iteration (24 steps of act/store, 5 epochs x 4 mini-batches) with the trivial env."""
    from rsl_rl.runners import OnPolicyRunner

    from ftnet.registry import load_task

    train = dataclasses.replace(load_task("go1_flat").train, cuda_graph_ppo=cuda_graph_ppo,
                                cuda_graph_capture_mode=capture_mode)
    runner = OnPolicyRunner(TrivialEnv(num_envs, device), train.to_rsl_rl(), log_dir=None, device=device)
    runner.learn(2)
    sync(device)
    t0 = time.perf_counter()
    runner.learn(iterations)
    sync(device)
    return 1000.0 * (time.perf_counter() - t0) / iterations


def ppo_on_fixed_rollout(cuda_graph_ppo: bool, device: str, num_envs: int, num_steps: int | None = None,
                         desired_kl: float | None = None, capture_mode: str = "global"):
    """go1_flat's PPO (rsl-rl's, or GraphPPO) holding one rollout of the trivial env, from fixed seeds: two calls
    with the same arguments give the same network and the same rollout, whichever PPO."""
    from rsl_rl.algorithms import PPO

    from ftnet.registry import load_task

    cfg = dataclasses.replace(load_task("go1_flat").train, cuda_graph_ppo=cuda_graph_ppo,
                              cuda_graph_capture_mode=capture_mode).to_rsl_rl()
    cfg["multi_gpu"] = None
    if num_steps is not None:
        cfg["num_steps_per_env"] = num_steps
    if desired_kl is not None:
        cfg["algorithm"]["desired_kl"] = desired_kl
    torch.manual_seed(0)
    env = TrivialEnv(num_envs, device)
    alg = PPO.construct_algorithm(env.get_observations(), env, cfg, device)
    torch.manual_seed(1)
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(cfg["num_steps_per_env"]):
            obs, rewards, dones, extras = env.step(alg.act(obs))
            alg.process_env_step(obs, rewards, dones, extras)
        alg.compute_returns(obs)
    return alg
