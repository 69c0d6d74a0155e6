"""Which legs a policy walks on: duty factor and mean normal load per foot, healthy robot, fixed command.

    python scripts/gait_loads.py --task go1_ft --checkpoint docs/results/go1_ft_h100_197M/model_1149.pt \
        [--latent encoder|adaptor] [--env_task TASK] [--cmd 0.35,0,0] [--worlds 8] [--steps 500] [--json out.json]

The evaluation env of ``ftnet.evaluation`` (nominal robot, flat ground, no noise, no faults), ``--worlds`` robots
from the standing pose; the first 100 policy steps (2 s) are skipped. Duty factor: the share of steps a foot's
touch sensor is above the contact threshold; load: its mean normal force (N); height: the mean height of its
sphere's lowest point above the ground (m). Also the reward rate of each term of the env's reward (w_i r_i per
second, Table I's weights), so that two gaits can be scored by one reward: ``--env_task go1_ft`` runs e.g. a
go1_flat policy (it reads only o_t) in go1_ft's env. Prints one line and, with ``--json``, writes the figures per
leg (FR, FL, RR, RL) and per term.
"""

from __future__ import annotations

import argparse
import json

import torch

from ftnet import go1
from ftnet.evaluation import EvalCfg, make_eval_env
from ftnet.cli import write_json
from ftnet.registry import load_task
from ftnet.runner import load_policy


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="go1_ft")
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--latent", choices=("encoder", "adaptor"), default="adaptor")
    p.add_argument("--env_task", default=None, help="the env (and reward) of this task (default: --task)")
    p.add_argument("--cmd", default="0.35,0,0")
    p.add_argument("--worlds", type=int, default=8)
    p.add_argument("--steps", type=int, default=500)
    p.add_argument("--device", default="cpu")
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    task = load_task(args.task)
    env = make_eval_env(load_task(args.env_task or args.task), args.worlds, args.device, EvalCfg())
    if env.faults is not None:
        env.set_faults([])
    cmd = tuple(float(v) for v in args.cmd.split(","))
    env.set_commands(cmd)
    _, policy = load_policy(env, task, args.checkpoint, args.device, latent=args.latent)
    obs = env.get_observations()
    rm = env.reward_manager
    contact = torch.zeros(4, device=env.device)
    force = torch.zeros(4, device=env.device)
    foot_z = torch.zeros(4, device=env.device)
    vx = torch.zeros((), device=env.device)
    n = 0
    with torch.inference_mode():
        for k in range(args.steps):
            obs, _, _, _ = env.step(policy(obs))
            if k == 99:
                rm.episode_sums.zero_()
            if k >= 100:
                contact += env.foot_contact.float().mean(0)
                force += env.foot_force.mean(0)
                foot_z += env.foot_pos[:, :, 2].mean(0)
                vx += env.base_lin_vel[:, 0].mean()
                n += 1
    out = {"task": args.task, "checkpoint": args.checkpoint, "latent": args.latent, "cmd": cmd,
           "worlds": args.worlds, "steps": args.steps, "mean_vx": float(vx / n),
           "duty_factor": dict(zip(go1.LEGS, (contact / n).tolist())),
           "mean_normal_force_n": dict(zip(go1.LEGS, (force / n).tolist())),
           "mean_foot_height_m": dict(zip(go1.LEGS, (foot_z / n).tolist())),
           "env_task": args.env_task or args.task,
           "reward_per_s": dict(zip(rm.names, (rm.episode_sums.mean(0) / (n * env.dt)).tolist()))}
    out["reward_per_s"]["total"] = sum(out["reward_per_s"].values())
    print(json.dumps({k: out[k] for k in ("checkpoint", "mean_vx", "duty_factor", "mean_normal_force_n",
                                          "mean_foot_height_m")}))
    write_json(args.json, out)
    return out


if __name__ == "__main__":
    main()
