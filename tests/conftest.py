"""Shared fixtures: one compiled Go1 model per test session, a few worlds, warp's CPU device."""

from __future__ import annotations

import dataclasses
import os

os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")

import pytest
import torch

torch.set_num_threads(1)



def load_script(name: str):
    """scripts/NAME.py (e.g. "heuristics/reward_rates") as a module (the scripts are not a package)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[1] / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name.replace("/", "_"), path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def torque_at_rest(env, error=0.1):
    """Actuator forces for a target error at rest, trunk in the air (forward only, no stepping)."""
    sim = env.sim
    sim.qpos[:, 0:3] = torch.tensor([0.0, 0.0, 1.0])
    sim.qpos[:, 3:7] = torch.tensor([1.0, 0.0, 0.0, 0.0])
    sim.qpos[:, 7:19] = env.default_dof_pos
    sim.qvel.zero_()
    sim.ctrl.copy_(env.default_dof_pos + error)
    sim.forward()
    return sim.actuator_force.clone()


@pytest.fixture(scope="session")
def flat_task():
    from ftnet.registry import load_task

    return load_task("go1_flat")


def make_env(task, num_envs: int = 4, **obs_overrides):
    from ftnet.envs.env import Go1Env

    obs = dataclasses.replace(task.env.observations, **obs_overrides)
    cfg = dataclasses.replace(task.env, num_envs=num_envs, observations=obs)
    return Go1Env(cfg, "cpu")


@pytest.fixture(scope="session")
def env(flat_task):
    """A 4-world go1_flat env without observation noise (tests reset it as they need)."""
    return make_env(flat_task, num_envs=4, add_noise=False)


@pytest.fixture(scope="session")
def ft_task():
    from ftnet.registry import load_task

    return load_task("go1_ft")


def _ft_flat(task):
    from ftnet.envs.env import Go1Env

    cfg = dataclasses.replace(
        task.env,
        num_envs=2,
        terrain=dataclasses.replace(task.env.terrain, kind="flat"),
        observations=dataclasses.replace(task.env.observations, add_noise=False),
    )
    return Go1Env(cfg, "cpu")


@pytest.fixture(scope="session")
def ft_flat_env(ft_task):
    """go1_ft's faults and randomisation on flat ground, 2 worlds, no observation noise."""
    return _ft_flat(ft_task)


@pytest.fixture(scope="session")
def ft_flat_train_env(ft_task):
    """Another ft_flat_env, for tests that roll out under ``torch.inference_mode`` as training does: the state
    tensors that leaves behind are inference tensors, which tests stepping ft_flat_env outside that mode could not
    update in place."""
    return _ft_flat(ft_task)
