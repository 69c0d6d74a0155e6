"""How much latent error the policy takes: the DynR trials driven by e_theta + r u instead of E_phi.

    python scripts/latent_noise.py --checkpoint pretrained/go1_ft_4096x2000 --radii 0 0.3 0.65 1.0 [--json P]

The dynamic-recovery protocol of ``ftnet.evaluation`` (0.35 m/s, a complete calf failure at 2 s, world k on leg
k % 4), with the policy reading the privileged latent E_theta(mu) plus an error of norm r in a random direction u
(one per trial, drawn once, added from the fault's onset on, as E_phi's error appears there). Beside
``scripts/adaptor_gap.py``, which measures the size of E_phi's own error (about 0.65 in a front-leg recovery
window): if errors of that size in random directions cost little, what fails with E_phi is the direction of
its error, not its size. Prints DynR and FTL per leg for each r; measured, not asserted.
"""

from __future__ import annotations

import argparse
from datetime import date

import torch

from ftnet import cli
from ftnet.evaluation import EvalCfg, fault_tolerant, make_eval_env, per_leg, recovery_trials


def latent_noise(task, checkpoint, radius: float, trials: int = 64, device: str = "cpu", seed: int = 0,
                 cfg: EvalCfg = EvalCfg()) -> dict:
    from ftnet.runner import load_policy

    env = make_eval_env(task, trials, device, cfg)
    runner, policy = load_policy(env, task, checkpoint, device, latent="encoder")
    actor = runner.alg.get_policy()
    if not hasattr(actor, "encoder_latent"):
        cli.fail(f"{task.name} has no latent E_theta")
    g = torch.Generator(device=device).manual_seed(seed)
    u = torch.randn(trials, actor.encoder.net[-1].out_features, device=device, generator=g)
    offset = radius * u / torch.linalg.norm(u, dim=-1, keepdim=True)
    exact = actor.encoder_latent

    def with_error(obs):
        return exact(obs) + torch.where(env.fault_active.unsqueeze(-1), offset, 0.0)

    actor.encoder_latent = with_error  # the policy's forward reads the latent through this method
    dyn = recovery_trials(env, policy, (cfg.speed, 0.0, 0.0), cfg, cfg.walk_s)
    ftl = fault_tolerant(dyn, cfg)
    return {"radius": radius, "DynR_per_leg": per_leg(dyn["recovered"]), "FTL_per_leg": per_leg(ftl),
            "DynR": 100.0 * float(dyn["recovered"].float().mean()), "FTL": 100.0 * float(ftl.float().mean())}


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True, help="a policy directory, e.g. pretrained/go1_ft_4096x2000")
    p.add_argument("--task", default=None)
    p.add_argument("--radii", type=float, nargs="+", default=[0.0, 0.3, 0.65, 1.0])
    p.add_argument("--trials", type=int, default=64)
    p.add_argument("--seed", type=int, default=0, help="of the error directions")
    p.add_argument("--device", default=None)
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    task, ckpt = cli.task_and_checkpoint(args.task, args.checkpoint, "logs", -1)
    device = cli.resolve_device(args.device)
    rows = []
    for r in args.radii:
        rows.append(latent_noise(task, ckpt, r, args.trials, device, args.seed))
        d, f = rows[-1]["DynR_per_leg"], rows[-1]["FTL_per_leg"]
        print(f"r = {r:.2f}: DynR {rows[-1]['DynR']:.1f} % (FR / FL / RR / RL {d['FR']:.0f} / {d['FL']:.0f} / "
              f"{d['RR']:.0f} / {d['RL']:.0f}), FTL {rows[-1]['FTL']:.1f} % ({f['FR']:.0f} / {f['FL']:.0f} / "
              f"{f['RR']:.0f} / {f['RL']:.0f})", flush=True)
    out = {"date": date.today().isoformat(),
           "card": cli.card_name(device),
           "command": cli.command_line("python scripts/latent_noise.py", argv),
           "task": task.name, "checkpoint": str(ckpt), "trials": args.trials, "seed": args.seed, "rows": rows}
    cli.write_json(args.json, out)
    return out


if __name__ == "__main__":
    main()
