"""How far a fault moves the privileged encoder's latent: ||E_theta(mu_fault) - E_theta(mu_normal)|| per fault.

    python scripts/latent_shift.py --task go1_ft --checkpoint pretrained/go1_ft/model_1149.pt [--json P]

mu is the env's privileged observation of the nominal robot (the evaluation env of ``ftnet.evaluation``: no
randomisation, flat ground) standing at its start pose, with one scripted fault in force: each leg's calf and
thigh at alpha = 0 (complete) and 0.3 (partial). A fault that E_theta maps close to the healthy latent is one the
policy cannot tell apart from health through E_theta; a large shift says the latent carries it (and leaves open
whether the policy uses it). Prints one line per task and, with ``--json``, writes the distances.
"""

from __future__ import annotations

import argparse

import torch

from ftnet import go1
from ftnet.cli import write_json
from ftnet.evaluation import EvalCfg, make_eval_env
from ftnet.faults import parse_fault
from ftnet.registry import load_task
from ftnet.runner import load_policy

FAULTS = tuple(f"{leg}_{joint}={alpha}" for leg in go1.LEGS for joint in ("calf", "thigh") for alpha in (0.0, 0.3))


def latent_shifts(task_name: str, checkpoint: str, device: str = "cpu") -> dict:
    task = load_task(task_name)
    env = make_eval_env(task, 1, device, EvalCfg())
    runner, _ = load_policy(env, task, checkpoint, device)
    actor = runner.alg.actor
    if not hasattr(actor, "encoder_latent"):
        raise SystemExit(f"{task_name}'s actor has no privileged encoder E_theta")
    z = {}
    with torch.inference_mode():
        for name in ("none", *FAULTS):
            env.set_faults([] if name == "none" else list(parse_fault(name)))
            z[name] = actor.encoder_latent(env.get_observations())[0].clone()
    return {"task": task_name, "checkpoint": checkpoint, "latent_norm_healthy": float(z["none"].norm()),
            "shift": {k: float((z[k] - z["none"]).norm()) for k in FAULTS}}


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="go1_ft")
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--device", default="cpu")
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    out = latent_shifts(args.task, args.checkpoint, args.device)
    print(args.task, f"|z_healthy| {out['latent_norm_healthy']:.3f}",
          " ".join(f"{k}:{v:.2f}" for k, v in out["shift"].items()))
    write_json(args.json, out)
    return out


if __name__ == "__main__":
    main()
