"""Which policy does a task's training objective prefer? Each reward term's rate in the task's training env.

    python scripts/heuristics/reward_rates.py --task go1_ft --checkpoint pretrained/go1_ft/model_999.pt \
        [--latent encoder|adaptor] [--env_task TASK] [--reward TERM=WEIGHT ...] [--worlds 64] [--steps 1000] \
        [--seed 1] [--json out.json]

Unlike ``scripts/heuristics/gait_loads.py`` (evaluation env: flat, nominal robot, no faults, one command), this runs the
policy in the training env of ``--env_task`` (default ``--task``) as PPO sees it: its terrain, domain
randomisation, observation noise, resampled commands, and motor faults drawn by Eq. 8 at random onsets, episodes
reset as in training. The policy acts deterministically (the mean action; ``--stochastic``: sampled, as in PPO's
rollouts, e.g. an untrained policy's exploration) with the latent PPO's rollouts use
(``--latent encoder``: E_theta(mu), the default) or the deployable one (``adaptor``). Two policies trained with
different rewards can then be scored by one reward: e.g. go1_ft_noheur's policy in go1_ft's env.

Reported per second of robot time: the objective (the per-step total PPO receives, after ``only_positive_rewards``
clips it at zero), w_i r_i per term (Table I's weights times dt, summed, divided by the time; their sum before
the clip as ``total``), the share of steps whose terms sum below zero (``clipped_share``: the clip gives PPO
nothing there), and falls (terminations that are not time-outs) per minute, over all steps and split by whether a fault is active in
that world at that step. The first ``--warmup`` steps (default 50) are left out. Prints one line and, with
``--json``, writes the figures.
"""

from __future__ import annotations

import argparse
import dataclasses
import json

import torch

from ftnet.envs.env import Go1Env
from ftnet import cli
from ftnet.cli import write_json
from ftnet.registry import load_task
from ftnet.learning.runner import load_policy


def rollout(task_name: str, checkpoint: str, env_task: str | None = None, latent: str = "encoder", worlds: int = 64,
            steps: int = 1000, warmup: int = 50, seed: int = 1, device: str = "cpu",
            rewards: dict[str, float] | None = None, stochastic: bool = False) -> tuple[dict, Go1Env]:
    """The figures of this script (the docstring above) and the env they were measured in; ``rewards`` sets
    reward weights of the env's task (``--reward``); ``stochastic`` samples the actions as PPO's rollouts do."""
    task = load_task(task_name)
    env_cfg = cli.with_reward_weights(load_task(env_task or task_name).env, rewards or {})
    env = Go1Env(dataclasses.replace(env_cfg, num_envs=worlds, seed=seed), device)
    runner, policy = load_policy(env, task, checkpoint, device, latent=latent)
    if stochastic:
        torch.manual_seed(seed)
        actor = runner.alg.get_policy()
        policy = lambda o: actor(o, stochastic_output=True)  # noqa: E731
    rm = env.reward_manager
    # row 0: healthy steps, row 1: steps with a fault active; one column per term
    sums = torch.zeros(2, len(rm.names), device=env.device)
    n_steps = torch.zeros(2, device=env.device)
    falls = torch.zeros(2, device=env.device)
    objective = torch.zeros(2, device=env.device)  # the reward PPO gets: the total after only_positive_rewards
    clipped = torch.zeros(2, device=env.device)  # steps whose terms sum below zero: the clip leaves PPO nothing
    record = [False]
    compute = rm.compute

    def compute_and_record(env_, valid=None):
        before = rm.episode_sums.clone()
        total = compute(env_, valid)
        if record[0]:
            faulted = env_.fault_active.long()
            sums.index_add_(0, faulted, rm.episode_sums - before)
            objective.index_add_(0, faulted, total)
            clipped.index_add_(0, faulted, ((rm.episode_sums - before).sum(-1) < 0).float())
            n_steps.index_add_(0, faulted, torch.ones_like(faulted, dtype=n_steps.dtype))
        return total

    rm.compute = compute_and_record  # this script's instrument only: the library's step is not changed
    obs = env.get_observations()
    with torch.inference_mode():
        for k in range(steps):
            record[0] = k >= warmup
            faulted = env.fault_active.long()  # the fault state as the step begins: falls are split by it
            obs, _, dones, extras = env.step(policy(obs))
            if record[0]:
                falls.index_add_(0, faulted, (dones.bool() & ~extras["time_outs"].bool()).float())
    seconds = n_steps * env.dt
    per_s = sums / seconds.clamp(min=1e-9).unsqueeze(1)
    total_s = sums.sum(0) / seconds.sum().clamp(min=1e-9)

    def rates(row: torch.Tensor) -> dict:
        d = dict(zip(rm.names, row.tolist()))
        d["total"] = float(row.sum())
        return d

    def by_state(x: torch.Tensor, scale: float = 1.0) -> dict:
        """``x`` (2,), summed over healthy and fault-active steps: per second (times ``scale``) of each time."""
        return {"all": float(x.sum() / seconds.sum().clamp(min=1e-9) * scale),
                "healthy": float(x[0] / seconds[0].clamp(min=1e-9) * scale),
                "fault_active": float(x[1] / seconds[1].clamp(min=1e-9) * scale)}

    out = {"task": task_name, "checkpoint": checkpoint, "latent": latent, "env_task": env_task or task_name,
           "actions": "sampled" if stochastic else "mean",
           "worlds": worlds, "steps": steps, "warmup": warmup, "seed": seed,
           "fault_active_share": float(n_steps[1] / n_steps.sum()),
           "objective_per_s": by_state(objective),
           "clipped_share": {"all": float(clipped.sum() / n_steps.sum().clamp(min=1)),
                             "healthy": float(clipped[0] / n_steps[0].clamp(min=1)),
                             "fault_active": float(clipped[1] / n_steps[1].clamp(min=1))},
           "reward_per_s": {"all": rates(total_s), "healthy": rates(per_s[0]), "fault_active": rates(per_s[1])},
           "falls_per_min": by_state(falls, 60.0)}
    return out, env


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="go1_ft")
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--latent", choices=("encoder", "adaptor"), default="encoder")
    p.add_argument("--env_task", default=None, help="the env (and reward) of this task (default: --task)")
    p.add_argument("--worlds", type=int, default=64)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--warmup", type=int, default=50)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--device", default="cpu")
    p.add_argument("--reward", action="append", default=[], metavar="TERM=WEIGHT",
                   help="set a reward weight of the env's task (as train.py --reward); weight 1 reports a term's "
                        "raw mean rate, e.g. --reward vhip_acceleration_abs=1")
    p.add_argument("--stochastic", action="store_true",
                   help="sample the actions from the policy's distribution, as PPO's rollouts do (default: the mean)")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    out, _ = rollout(a.task, a.checkpoint, a.env_task, a.latent, a.worlds, a.steps, a.warmup, a.seed, a.device,
                     cli.reward_overrides(a.reward), a.stochastic)
    out["rewards_set"] = cli.reward_overrides(a.reward)
    print(json.dumps({"checkpoint": a.checkpoint, "env_task": out["env_task"],
                      "objective_per_s": {k: round(v, 4) for k, v in out["objective_per_s"].items()},
                      "clipped_share": {k: round(v, 3) for k, v in out["clipped_share"].items()},
                      "terms_total_per_s": {k: round(v["total"], 4) for k, v in out["reward_per_s"].items()},
                      "falls_per_min": {k: round(v, 3) for k, v in out["falls_per_min"].items()},
                      "fault_active_share": round(out["fault_active_share"], 3)}))
    write_json(a.json, out)
    return out


if __name__ == "__main__":
    main()
