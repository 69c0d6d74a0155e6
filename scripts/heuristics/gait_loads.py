"""Which legs a policy walks on: duty factor and mean normal load per foot, healthy robot, fixed command.

    python scripts/heuristics/gait_loads.py --task go1_ft --checkpoint pretrained/go1_ft/model_1149.pt \
        [--latent encoder|adaptor] [--env_task TASK] [--cmd 0.35,0,0] [--worlds 8] [--steps 500] [--json out.json]

:func:`ftnet.evaluation.protocols.healthy_gait` (what ``python -m ftnet.eval`` reports as ``gait``) in the evaluation env of
``--env_task`` (default ``--task``; nominal robot, flat ground, no noise, no faults), ``--worlds`` robots from the
standing pose; the first 100 policy steps (2 s) are skipped. Duty factor: the share of steps a foot's touch sensor
is above the contact threshold; load: its mean normal force (N); height: the mean height of its sphere's lowest
point above the ground (m); feet in use: duty factor >= 0.25. Also the reward rate of each term of the env's
reward (w_i r_i per second), so that two gaits can be scored by one reward: ``--env_task go1_ft`` runs e.g. a
go1_flat policy (it reads only o_t) in go1_ft's env. Prints one line and, with ``--json``, writes the figures.
"""

from __future__ import annotations

import argparse
import json

from ftnet.cli import write_json
from ftnet.evaluation.protocols import EvalCfg, healthy_gait, make_eval_env
from ftnet.registry import load_task
from ftnet.learning.runner import load_policy


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="go1_ft")
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--latent", choices=("encoder", "adaptor"), default="adaptor")
    p.add_argument("--env_task", default=None, help="the env (and reward) of this task (default: --task)")
    p.add_argument("--cmd", default="0.35,0,0", help="forward speed; the lateral and yaw parts must be 0")
    p.add_argument("--worlds", type=int, default=8)
    p.add_argument("--steps", type=int, default=500)
    p.add_argument("--device", default="cpu")
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    vx, vy, wz = (float(v) for v in args.cmd.split(","))
    if vy or wz:
        p.error("--cmd: the healthy gait is measured walking straight (vx,0,0)")
    cfg = EvalCfg(speed=vx)
    env = make_eval_env(load_task(args.env_task or args.task), args.worlds, args.device, cfg)
    _, policy = load_policy(env, load_task(args.task), args.checkpoint, args.device, latent=args.latent)
    gait = healthy_gait(env, policy, cfg, args.steps)
    gait["reward_per_s"]["total"] = sum(gait["reward_per_s"].values())
    out = {"task": args.task, "checkpoint": args.checkpoint, "latent": args.latent,
           "env_task": args.env_task or args.task, **gait}
    print(json.dumps({k: out[k] for k in ("checkpoint", "mean_vx", "yaw_rate", "feet_in_use", "duty", "load_n")}))
    write_json(args.json, out)
    return out


if __name__ == "__main__":
    main()
