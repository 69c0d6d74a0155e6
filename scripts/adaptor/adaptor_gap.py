"""Where the deployable adaptor differs from the privileged encoder: ||e_phi - e_theta|| through the DynR trials.

    python scripts/adaptor/adaptor_gap.py --checkpoint pretrained/go1_ft_4096x2000 [--trials 64] [--device cpu] [--json P]

The dynamic-recovery protocol of ``ftnet.evaluation.protocols`` (walking at 0.35 m/s, a complete calf failure at 2 s,
world k on leg k % 4), driven by E_phi as deployed. At every step of every trial the gap between the latent E_phi
reads from the history, e_phi, and the one E_theta reads from the true parameters mu, e_theta, is recorded, with
||e_theta - e_theta,healthy|| (how far the fault moves the target) beside it. Reported per failed leg and per phase:
before the fault, the recovery window (``recovery_s`` = 3 s after the onset) and after it; for the trials that
fell, the gap over the 0.5 s before the fall against the same phase in the trials that did not. Steps after a
fall (the env resets the world) are left out. ``follow`` says how far E_phi goes along E_theta's move: with each
latent's change from its value the step before the onset, d_phi and d_theta, the least-squares scalar

    beta = sum <d_phi, d_theta> / sum ||d_theta||^2        (over the phase's steps and the leg's trials)

(1: E_phi follows all of the way, 0.5: half of it; the ``--shrinks`` beta of ``scripts/adaptor/latent_noise.py``
drives the policy with E_theta moved that share), and the cosine sum <d_phi, d_theta> / sqrt(sum ||d_phi||^2 sum
||d_theta||^2) (1: the same direction). Prints one table and, with ``--json``, writes the figures.
"""

from __future__ import annotations

import argparse
from datetime import date

import torch

from ftnet import cli
from ftnet import go1
from ftnet.evaluation.protocols import EvalCfg, fault_tolerant, make_eval_env, per_leg, recovery_trials

PHASES = ("before", "window", "after")


def shift_followed(d_phi: torch.Tensor, d_theta: torch.Tensor, mask: torch.Tensor) -> dict:
    """How far one latent's change d_phi (..., dim) goes along another's, d_theta, over the entries where ``mask``
    (...) holds: ``beta``, the least-squares scalar of d_phi ~ beta d_theta, sum <d_phi, d_theta> / sum
    ||d_theta||^2, and ``cosine``, sum <d_phi, d_theta> / sqrt(sum ||d_phi||^2 sum ||d_theta||^2). None where the
    mask is empty or d_theta is zero."""
    m = mask & ~torch.isnan(d_phi).any(-1) & ~torch.isnan(d_theta).any(-1)
    if not m.any():
        return {"beta": None, "cosine": None}
    a, b = d_phi[m], d_theta[m]
    dot, bb, aa = (a * b).sum(), (b * b).sum(), (a * a).sum()
    if bb <= 0:
        return {"beta": None, "cosine": None}
    return {"beta": float(dot / bb), "cosine": float(dot / torch.sqrt(aa * bb)) if aa > 0 else None}


def adaptor_gap(task, checkpoint, trials: int = 64, device: str = "cpu", cfg: EvalCfg = EvalCfg()) -> dict:
    from ftnet.learning.runner import load_policy

    env = make_eval_env(task, trials, device, cfg)
    runner, policy = load_policy(env, task, checkpoint, device, latent="adaptor")
    actor = runner.alg.get_policy()
    if not hasattr(actor, "adaptor_latent"):
        cli.fail(f"{task.name} has no adaptor E_phi")
    n, steps = env.num_envs, int((cfg.onset_s + cfg.recovery_s + cfg.walk_s) / env.dt) + 2
    latents = {}  # "theta", "phi": (steps, n, dim), NaN where not recorded (step 0, and after a fall)

    fallen_before = torch.zeros(n, dtype=torch.bool, device=env.device)

    def observe(k, obs, fell):
        alive = ~fallen_before  # the step a world falls in still belongs to its trial
        for name, e in (("theta", actor.encoder_latent(obs)), ("phi", actor.adaptor_latent(obs))):
            if name not in latents:
                latents[name] = torch.full((steps, n, e.shape[-1]), float("nan"), device=env.device)
            latents[name][k] = torch.where(alive.unsqueeze(-1), e, float("nan"))
        fallen_before.copy_(fell)

    with torch.inference_mode():
        dyn = recovery_trials(env, policy, (cfg.speed, 0.0, 0.0), cfg, cfg.walk_s, observe=observe)
    theta, phi = latents["theta"], latents["phi"]
    gap = torch.linalg.norm(phi - theta, dim=-1)
    shift = torch.linalg.norm(theta - theta[1], dim=-1)  # from the first step's latent, the healthy robot's
    onset, window_end = dyn["onset"].to(env.device), dyn["window_end"].to(env.device)
    k = torch.arange(steps, device=env.device).unsqueeze(1)
    phase_masks = {"before": k < onset, "window": (k >= onset) & (k <= window_end), "after": k > window_end}
    fall_step = torch.where(torch.isnan(gap), -1, k).amax(dim=0)  # last recorded step per world
    pre_fall = (k > fall_step - int(0.5 / env.dt)) & (k <= fall_step)
    worlds = torch.arange(n, device=env.device)
    moved = {name: lat - lat[(onset - 1).clamp(min=1), worlds] for name, lat in latents.items()}

    def mean(x, mask):
        """Mean of x over mask where recorded; None where nothing was."""
        m = mask & ~torch.isnan(x)
        return float(torch.where(m, x, 0.0).sum() / m.sum()) if m.any() else None

    legs = torch.arange(n, device=env.device) % 4
    out = {"task": task.name, "checkpoint": str(checkpoint), "trials": n,
           "DynR_per_leg": per_leg(dyn["recovered"]), "FTL_per_leg": per_leg(fault_tolerant(dyn, cfg)),
           "gap": {}, "target_shift": {}, "follow": {}, "falls": {}}
    for i, leg in enumerate(go1.LEGS):
        on_leg = legs == i
        out["gap"][leg] = {p: mean(gap, m & on_leg) for p, m in phase_masks.items()}
        out["target_shift"][leg] = {p: mean(shift, m & on_leg) for p, m in phase_masks.items()}
        out["follow"][leg] = {p: shift_followed(moved["phi"], moved["theta"], phase_masks[p] & on_leg)
                              for p in ("window", "after")}
        fell = dyn["fell"] & on_leg
        out["falls"][leg] = {"trials": int(fell.sum()), "gap_last_0.5_s": mean(gap, pre_fall & fell),
                             "gap_window_not_fallen": mean(gap, phase_masks["window"] & on_leg & ~dyn["fell"])}
    return out


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True, help="a run directory (e.g. pretrained/go1_ft_4096x2000)")
    p.add_argument("--task", default=None, help="default: the checkpoint's")
    p.add_argument("--trials", type=int, default=64)
    p.add_argument("--device", default="cpu")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    cli.setup_torch(a.device)
    task, ckpt = cli.task_and_checkpoint(a.task, a.checkpoint, "logs", -1, default_task="go1_ft")
    out = adaptor_gap(task, ckpt, a.trials, a.device)
    print(f"{out['checkpoint']}: ||e_phi - e_theta|| before / window / after, ||e_theta - e_theta,healthy|| "
          "window, E_phi's share of E_theta's move (beta, cosine) window / after, DynR, falls (gap over their last 0.5 s)")
    for leg in go1.LEGS:
        g, f = out["gap"][leg], out["falls"][leg]
        last = f"{f['gap_last_0.5_s']:.2f}" if f["gap_last_0.5_s"] is not None else "-"
        fw = " / ".join("-" if v["beta"] is None else f"{v['beta']:.2f}, "
                        + ("-" if v["cosine"] is None else f"{v['cosine']:.2f}") for v in out["follow"][leg].values())
        print(f"{leg}: {g['before']:.2f} / {g['window']:.2f} / {g['after']:.2f}, "
              f"{out['target_shift'][leg]['window']:.2f}, {fw}, {out['DynR_per_leg'][leg]:.0f} %, {f['trials']} ({last})")
    cli.write_json(a.json, {"date": date.today().isoformat(), "card": a.device,
                            "command": cli.command_line("python scripts/adaptor/adaptor_gap.py", argv), **out})
    return out


if __name__ == "__main__":
    main()
