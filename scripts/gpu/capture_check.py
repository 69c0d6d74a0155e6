"""Before a screen on a fresh card: does go1_ft's env step record as a CUDA graph with resets in it (since
2026-12-21 a reset runs mujoco_warp's kinematics pass, which then joins torch's capture as an external one)?

    python3 scripts/gpu/capture_check.py     # prints CAPTURE_OK True|False and the largest COM speed

256 worlds, 0.2 s episodes (a reset of every world every 10 steps, recorded and replayed), 30 steps of random
actions. If it prints False (or fails), run the screen with ``--train_args "--adaptor_iterations 0 --cuda_graph_ppo"``
(PPO's graph alone, the env step eager) and report the error.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(ROOT / "src"), str(ROOT)]

import torch  # noqa: E402

from ftnet.envs.env import Go1Env  # noqa: E402
from ftnet.registry import load_task  # noqa: E402

task = load_task("go1_ft")
cfg = dataclasses.replace(task.env, num_envs=256,
                          termination=dataclasses.replace(task.env.termination, episode_length_s=0.2))
env = Go1Env(cfg, "cuda")
for _ in range(30):
    env.step(0.3 * torch.randn(256, 12, device="cuda"))
torch.cuda.synchronize()
print("CAPTURE_OK", bool(env._step_graph is not None and env._step_graph.recorded),
      float(env.com_vel.norm(dim=1).max()))
