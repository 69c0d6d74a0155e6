"""How many contacts and constraint rows a task's scene really uses, against what it allocates (SimCfg.nconmax,
njmax): the measurement that sizes them (issue #35, a cheaper go1_ft scene).

    python scripts/perf/scene_sizes.py --load_run pretrained/go1_ft_noheur --num_envs 64 --steps 1000 --json P
    python scripts/perf/scene_sizes.py --task go1_ft --random_actions --num_envs 64 --steps 1000 --json P

A committed policy walks in the task's own training env (its faults, terrain, randomisation and commands; falls
and their resets included), or with ``--random_actions`` a policy as PPO starts it (actions N(0, 1), the initial
noise std, on a zero mean: the robot stumbles and falls), and after every policy step the script reads mujoco_warp's counters of the last
physics substep: contacts per world (from ``contact.worldid`` of the ``nacon`` active contacts) and constraint
rows per world (``nefc``: contacts x 4 pyramid edges, joint limits, ...). Reported: the maximum, the 99.9th and
99th percentiles and the mean of each over all worlds and steps, beside the allocation, and whether any step
overflowed a buffer (``Sim/`` overflow bits). mujoco_warp allocates ``nconmax x nworld`` contacts for all worlds
together and ``njmax`` rows per world; kernels over those sizes cost time whether the rows are used or not.
Measured, not asserted: the JSON names the card, the date and the command.
"""

from __future__ import annotations

import argparse
import dataclasses
from datetime import date

import numpy as np
import torch

from ftnet import cli
from ftnet.envs.sim import BUFFER_OVERFLOWS


def scene_sizes(task, checkpoint, num_envs: int, steps: int, device: str = "cpu", latent: str = "adaptor",
                policy=None) -> dict:
    """The counters over ``steps`` policy steps of ``num_envs`` worlds, driven by ``policy`` (obs -> actions) or
    the checkpoint's policy, or with neither random actions."""
    from ftnet.envs.env import Go1Env
    from ftnet.learning.runner import load_policy

    env = Go1Env(dataclasses.replace(task.env, num_envs=num_envs), device)
    if policy is None and checkpoint is None:
        g = torch.Generator(device=device).manual_seed(0)

        def policy(obs):
            return torch.randn(num_envs, env.num_actions, device=device, generator=g)
    elif policy is None:
        _, policy = load_policy(env, task, checkpoint, device, latent=latent)
    d = env.sim.d
    contacts, rows, overflows = [], [], 0
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(steps):
            obs, _, _, _ = env.step(policy(obs))
            n = int(d.nacon.numpy()[0])
            world = d.contact.worldid.numpy()[:n]
            contacts.append(np.bincount(world, minlength=num_envs))
            rows.append(d.nefc.numpy().copy())
            overflows += int((env.sim.overflow & BUFFER_OVERFLOWS).ne(0).sum())
    contacts, rows = np.stack(contacts), np.stack(rows)

    def summary(a: np.ndarray, allocated: int) -> dict:
        return {"allocated_per_world": allocated, "max": int(a.max()), "p99.9": float(np.percentile(a, 99.9)),
                "p99": float(np.percentile(a, 99)), "mean": float(a.mean()),
                "max_mean_over_worlds": float(a.mean(axis=1).max())}

    return {"contacts_per_world": summary(contacts, env.sim.nconmax),
            "constraint_rows_per_world": summary(rows, env.sim.njmax),
            "worlds_x_steps_with_buffer_overflow": overflows, "num_envs": num_envs, "steps": steps}


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--load_run", default=None, help="a policy directory, e.g. pretrained/go1_ft_noheur")
    p.add_argument("--random_actions", action="store_true", help="no policy: actions N(0, 1) (needs --task)")
    p.add_argument("--task", default=None, help="the scene's task (default: the checkpoint's)")
    p.add_argument("--checkpoint", type=int, default=-1)
    p.add_argument("--num_envs", type=int, default=64)
    p.add_argument("--steps", type=int, default=1000, help="policy steps (50 Hz)")
    p.add_argument("--device", default=None)
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    if args.random_actions == (args.load_run is not None):
        cli.fail("give --load_run DIR or --random_actions --task TASK")
    if args.random_actions:
        if args.task is None:
            cli.fail("--random_actions needs --task")
        task, ckpt = cli.resolve_task(args.task), None
    else:
        task, ckpt = cli.task_and_checkpoint(args.task, args.load_run, "logs", args.checkpoint)
    device = cli.resolve_device(args.device)
    out = {"date": date.today().isoformat(), "card": cli.card_name(device),
           "command": cli.command_line("python scripts/perf/scene_sizes.py", argv),
           "task": task.name, "checkpoint": str(ckpt) if ckpt else "random actions N(0, 1)",
           **scene_sizes(task, ckpt, args.num_envs, args.steps, device)}
    c, r = out["contacts_per_world"], out["constraint_rows_per_world"]
    print(f"{task.name}: contacts per world max {c['max']} (p99.9 {c['p99.9']:.0f}, mean {c['mean']:.1f}) of "
          f"{c['allocated_per_world']} allocated; constraint rows max {r['max']} (p99.9 {r['p99.9']:.0f}, mean "
          f"{r['mean']:.1f}) of {r['allocated_per_world']}; overflows {out['worlds_x_steps_with_buffer_overflow']}")
    cli.write_json(args.json, out)
    return out


if __name__ == "__main__":
    main()
