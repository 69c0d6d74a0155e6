"""One benchmark row: a task at a world count on one device, from the physics ceiling (the captured physics alone)
through ``env.step()`` (eager and replaying its recorded torch part) to training iterations (rsl-rl's update,
GraphPPO, the recorded rollout) and, optionally, their profile."""

from __future__ import annotations

import dataclasses
import gc
import time

import torch

from ftnet.perf.timing import gpu_mem_gb, rate, sync, timed


def training_runner(env, task, task_name: str, device: str, cuda_graph_ppo: bool, capture_mode: str = "global",
                     cuda_graph_rollout: bool = False):
    """The bench's FTNetRunner on ``env``, after its warm-up iterations (the graphs' recordings: one, two with the
    recorded rollout, which collects the first iteration eagerly)."""
    from ftnet.learning.runner import FTNetRunner

    train = dataclasses.replace(task.train, cuda_graph_ppo=cuda_graph_ppo, cuda_graph_capture_mode=capture_mode)
    runner = FTNetRunner(env, train.to_rsl_rl(), log_dir=None, device=device, task_name=task_name,
                         cuda_graph_rollout=cuda_graph_rollout)
    runner.learn(2 if cuda_graph_rollout else 1)
    return runner


def bench_training(env, task, task_name: str, device: str, iterations: int, cuda_graph_ppo: bool,
                    capture_mode: str = "global", cuda_graph_rollout: bool = False) -> dict:
    """``iterations`` timed FTNetRunner iterations on ``env`` (after the warm-up) and where their time goes."""
    runner = training_runner(env, task, task_name, device, cuda_graph_ppo, capture_mode, cuda_graph_rollout)
    spent = {"update": 0.0, "adaptor": 0.0}
    for name, key in (("update", "update"), ("update_adaptor", "adaptor")):
        if hasattr(runner.alg, name):  # time it between two synchronisations (one pair per iteration)
            setattr(runner.alg, name, timed(getattr(runner.alg, name), spent, key, device))
    sync(device)
    t0 = time.perf_counter()
    runner.learn(iterations)
    sync(device)
    total = time.perf_counter() - t0
    del runner
    return {"train_steps_per_s": iterations * task.train.num_steps_per_env * env.num_envs / total,
            "train_collect_s_per_iter": (total - spent["update"]) / iterations,
            "train_update_s_per_iter": (spent["update"] - spent["adaptor"]) / iterations,
            "train_adaptor_s_per_iter": spent["adaptor"] / iterations}


def bench_task(task_name: str, num_envs: int, device: str, steps: int, train_iterations: int,
               cuda_graph_ppo: bool = False, capture_env_step: bool = False, capture_mode: str = "global",
               sim: tuple[str, ...] = (), profile_iterations: int = 0, cuda_graph_rollout: bool = False) -> dict:
    from ftnet.cli import field_overrides
    from ftnet.envs.env import Go1Env
    from ftnet.registry import load_task

    task = load_task(task_name)
    sim_cfg = field_overrides(dataclasses.replace(task.env.sim, capture_env_step=capture_env_step), list(sim), "--sim")
    task = dataclasses.replace(task, env=dataclasses.replace(task.env, sim=sim_cfg))
    cfg = dataclasses.replace(task.env, num_envs=num_envs)
    t0 = time.perf_counter()
    env = Go1Env(cfg, device)
    sync(device)
    setup_s = time.perf_counter() - t0
    g = torch.Generator(device=device).manual_seed(0)
    actions = [torch.randn(num_envs, 12, device=device, generator=g) * 0.5 for _ in range(8)]
    targets = [env.default_dof_pos + 0.25 * a for a in actions]

    k = [0]

    def physics() -> None:
        env.sim.ctrl.copy_(targets[k[0] % 8])
        env.sim.step()
        k[0] += 1

    def env_step() -> None:
        env.step(actions[k[0] % 8])
        k[0] += 1

    rate(physics, 10, num_envs, device)  # warm-up
    row = {"task": task_name, "num_envs": num_envs, "device": device, "setup_s": setup_s,
           "nconmax": sim_cfg.nconmax, "njmax": sim_cfg.njmax,
           "compile_s": env.sim.compile_time_s}
    row["physics_steps_per_s"] = rate(physics, steps, num_envs, device)
    env.reset(torch.ones(num_envs, dtype=torch.bool, device=device))
    env.capture_step = False
    rate(env_step, 10, num_envs, device)
    row["env_steps_per_s"] = rate(env_step, steps, num_envs, device)
    row["env_over_physics"] = row["env_steps_per_s"] / row["physics_steps_per_s"]
    if capture_env_step:  # the same env replaying its recorded step (recorded in the warm-up)
        env.capture_step = True
        t0 = time.perf_counter()
        rate(env_step, 10, num_envs, device)
        row["env_record_s"] = time.perf_counter() - t0  # the recording and the first 10 steps
        row["env_captured_steps_per_s"] = rate(env_step, steps, num_envs, device)
        row["env_captured_over_physics"] = row["env_captured_steps_per_s"] / row["physics_steps_per_s"]
    if train_iterations > 0:
        if cuda_graph_ppo:  # rsl-rl's own update first, on the same env: the two training rates side by side
            stock = bench_training(env, task, task_name, device, train_iterations, False)
            row.update({k.replace("train_", "train_stock_", 1): v for k, v in stock.items()})
        row.update(bench_training(env, task, task_name, device, train_iterations, cuda_graph_ppo, capture_mode))
        row["train_over_physics"] = row["train_steps_per_s"] / row["physics_steps_per_s"]
        if cuda_graph_rollout:  # the same, each iteration's collection one recorded graph (ftnet.learning.rollout)
            rec = bench_training(env, task, task_name, device, train_iterations, cuda_graph_ppo, capture_mode, True)
            row.update({k.replace("train_", "train_rollout_", 1): v for k, v in rec.items()})
            row["train_rollout_over_physics"] = row["train_rollout_steps_per_s"] / row["physics_steps_per_s"]
    if profile_iterations > 0:  # the same runner's path under the profiler (ftnet.perf.profiling)
        from ftnet.perf.profiling import profile_runner

        runner = training_runner(env, task, task_name, device, cuda_graph_ppo, capture_mode)
        row["profile"] = profile_runner(runner, device, profile_iterations)
        del runner
    row["gpu_mem_gb"] = gpu_mem_gb(device)
    del env
    gc.collect()
    if device.startswith("cuda"):
        torch.cuda.empty_cache()
    return row
