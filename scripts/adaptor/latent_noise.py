"""How much latent error the policy takes: the DynR trials driven by e_theta + r u, or e_theta late, not E_phi.

    python scripts/adaptor/latent_noise.py --checkpoint pretrained/go1_ft_4096x2000 --radii 0 0.3 0.65 1.0 [--json P]
    python scripts/adaptor/latent_noise.py --checkpoint pretrained/go1_ft_4096x2000 --delays 0 0.25 0.5 1.0 [--json P]

The dynamic-recovery protocol of ``ftnet.evaluation.protocols`` (0.35 m/s, a complete calf failure at 2 s, world k on leg
k % 4), with the policy reading the privileged latent E_theta(mu) plus an error of norm r in a random direction u
(one per trial, drawn once, added from the fault's onset on, as E_phi's error appears there). Beside
``scripts/adaptor/adaptor_gap.py``, which measures the size of E_phi's own error (about 0.65 in a front-leg recovery
window): if errors of that size in random directions cost little, what fails with E_phi is the direction of
its error, not its size. With ``--delays`` the policy reads E_theta(mu) as it was d seconds earlier (a pure
delay, e_theta(t - d)): E_phi names the failed leg only 0.25-0.5 s after a complete failure (``python -m
ftnet.evaluation.analysis``, ``leg_identification``), so a delay of that size shows whether the late latent alone costs the
recovery. With ``--shrinks`` it reads e_0 + beta (e_theta - e_0), e_0 the healthy latent: E_phi follows a front-leg
failure about half of the way (``adaptor_gap.py``), and beta = 0.5 shows whether falling short alone costs it;
``--shrinks B --adaptor`` does the same to e_phi (beta > 1: does E_phi point the right way, only not far enough?).
Prints DynR and FTL per leg for each r (or d, or beta); measured, not asserted.
"""

from __future__ import annotations

import argparse
from datetime import date

import torch

from ftnet import cli
from ftnet.evaluation.protocols import EvalCfg, fault_tolerant, make_eval_env, per_leg, recovery_trials


def _trials_with_latent(task, checkpoint, trials: int, device: str, cfg: EvalCfg, make_latent,
                        latent: str = "encoder") -> dict:
    """The DynR trials with the policy reading ``make_latent(encoder_latent, env)`` in place of E_theta(mu) (with
    ``latent`` "adaptor": ``make_latent(adaptor_latent, env)`` in place of E_phi)."""
    from ftnet.learning.runner import load_policy

    env = make_eval_env(task, trials, device, cfg)
    runner, policy = load_policy(env, task, checkpoint, device, latent=latent)
    actor = runner.alg.get_policy()
    name = f"{latent}_latent"
    if not hasattr(actor, name):
        cli.fail(f"{task.name} has no latent {'E_theta' if latent == 'encoder' else 'E_phi'}")
    setattr(actor, name, make_latent(getattr(actor, name), env))  # the policy reads it once per step
    dyn = recovery_trials(env, policy, (cfg.speed, 0.0, 0.0), cfg, cfg.walk_s)
    ftl = fault_tolerant(dyn, cfg)
    return {"DynR_per_leg": per_leg(dyn["recovered"]), "FTL_per_leg": per_leg(ftl),
            "DynR": 100.0 * float(dyn["recovered"].float().mean()), "FTL": 100.0 * float(ftl.float().mean())}


def latent_noise(task, checkpoint, radius: float, trials: int = 64, device: str = "cpu", seed: int = 0,
                 cfg: EvalCfg = EvalCfg()) -> dict:
    """The DynR trials with e_theta + radius u from each trial's onset on, u a random unit direction per trial."""
    def with_error(exact, env):
        g = torch.Generator(device=device).manual_seed(seed)
        u = torch.randn(trials, exact(env.get_observations()).shape[-1], device=device, generator=g)
        offset = radius * u / torch.linalg.norm(u, dim=-1, keepdim=True)
        return lambda obs: exact(obs) + torch.where(env.fault_active.unsqueeze(-1), offset, 0.0)

    return {"radius": radius, **_trials_with_latent(task, checkpoint, trials, device, cfg, with_error)}


def delayed(latent_fn, lag: int):
    """``latent_fn`` read ``lag`` calls late: the k-th call returns the value of call max(k - lag, 0)."""
    past = []

    def late(obs):
        past.append(latent_fn(obs))
        del past[:-(lag + 1)]  # keep the values of calls k - lag, ..., k
        return past[0]

    return late


def latent_delay(task, checkpoint, delay_s: float, trials: int = 64, device: str = "cpu",
                 cfg: EvalCfg = EvalCfg()) -> dict:
    """The DynR trials with the policy reading e_theta(t - delay_s) (the first latent until then)."""
    lag = {}

    def late(exact, env):
        lag["steps"] = round(delay_s / env.dt)
        return delayed(exact, lag["steps"])

    rates = _trials_with_latent(task, checkpoint, trials, device, cfg, late)
    return {"delay_s": delay_s, "delay_steps": lag["steps"], **rates}


def shrunk(latent_fn, beta: float):
    """``latent_fn`` moved only ``beta`` of the way from its first value: e_0 + beta (e - e_0), e_0 the value of
    the first call (the healthy robot's latent, per world)."""
    first = []

    def part_way(obs):
        e = latent_fn(obs)
        if not first:
            first.append(e.clone())
        return first[0] + beta * (e - first[0])

    return part_way


def latent_shrink(task, checkpoint, beta: float, trials: int = 64, device: str = "cpu",
                  cfg: EvalCfg = EvalCfg(), latent: str = "encoder") -> dict:
    """The DynR trials with the policy reading e_theta (``latent`` "adaptor": e_phi) moved ``beta`` of the way from
    its healthy value (beta > 1 goes further)."""
    rates = _trials_with_latent(task, checkpoint, trials, device, cfg, lambda exact, env: shrunk(exact, beta),
                                latent)
    return {"beta": beta, "latent": latent, **rates}


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True, help="a policy directory, e.g. pretrained/go1_ft_4096x2000")
    p.add_argument("--task", default=None)
    p.add_argument("--radii", type=float, nargs="+", default=[0.0, 0.3, 0.65, 1.0])
    p.add_argument("--delays", type=float, nargs="+", default=None,
                   help="seconds; instead of --radii: the policy reads e_theta this long after the fact")
    p.add_argument("--shrinks", type=float, nargs="+", default=None,
                   help="instead of --radii: the policy reads e_0 + beta (e_theta - e_0), e_0 its healthy latent")
    p.add_argument("--adaptor", action="store_true", help="--shrinks on E_phi's latent instead of E_theta's")
    p.add_argument("--trials", type=int, default=64)
    p.add_argument("--seed", type=int, default=0, help="of the error directions")
    p.add_argument("--device", default=None)
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    task, ckpt = cli.task_and_checkpoint(args.task, args.checkpoint, "logs", -1)
    device = cli.resolve_device(args.device)
    rows = []
    if args.delays is not None:
        symbol, values = "d", args.delays
        measure = lambda x: latent_delay(task, ckpt, x, args.trials, device)  # noqa: E731
    elif args.shrinks is not None:
        symbol, values, latent = "beta", args.shrinks, "adaptor" if args.adaptor else "encoder"
        measure = lambda x: latent_shrink(task, ckpt, x, args.trials, device, latent=latent)  # noqa: E731
    else:
        symbol, values = "r", args.radii
        measure = lambda x: latent_noise(task, ckpt, x, args.trials, device, args.seed)  # noqa: E731
    for x in values:
        rows.append(measure(x))
        d, f = rows[-1]["DynR_per_leg"], rows[-1]["FTL_per_leg"]
        print(f"{symbol} = {x:.2f}: DynR {rows[-1]['DynR']:.1f} % (FR / FL / RR / RL {d['FR']:.0f} / {d['FL']:.0f} / "
              f"{d['RR']:.0f} / {d['RL']:.0f}), FTL {rows[-1]['FTL']:.1f} % ({f['FR']:.0f} / {f['FL']:.0f} / "
              f"{f['RR']:.0f} / {f['RL']:.0f})", flush=True)
    out = {"date": date.today().isoformat(),
           "card": cli.card_name(device),
           "command": cli.command_line("python scripts/adaptor/latent_noise.py", argv),
           "task": task.name, "checkpoint": str(ckpt), "trials": args.trials, "seed": args.seed, "rows": rows}
    cli.write_json(args.json, out)
    return out


if __name__ == "__main__":
    main()
