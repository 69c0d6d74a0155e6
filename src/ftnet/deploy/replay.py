"""Replay a deployment's log through its policy: where do the actions diverge from what ran?

    python -m ftnet.deploy.replay out/deploy [--policy DIR] [--tol 1e-5] [--json replay.json]

Every policy step in ``log.json`` recorded its observation o_t, the latent e it used and the action. The replay
feeds each logged o_t and e to the exported actor again (the policy folder the run used, ``summary.json``'s
``policy``, or ``--policy``) and compares the actions; and it recomputes E_phi from the logged observations, the
history as the runtime keeps it (the newest first, the run's first observation standing in for the past), and
compares that latent with the one the step used, both as it is and one step late (in real time the adaptor runs
in its own thread, so the latent a step reads may be one adaptor period old). Prints one line and, with ``--json``,
the figures: the largest action and latent differences, the first step past ``--tol``, and the share of steps whose
latent matches the history's or the previous one's. A policy that was changed, a different torch, or an
observation computed differently on the robot shows as a divergence from its first step. ``--backend onnx``
replays a TorchScript run through the ONNX models (their differences, about 1e-6, show against a small ``--tol``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from ftnet.deploy.runtime import PolicyBundle


def replay(records: list[dict], bundle: PolicyBundle, tol: float = 1e-5) -> dict:
    """The figures of the module docstring for ``records`` (log.json's, every policy step) and ``bundle``."""
    if not records:
        raise ValueError("the log holds no policy step")
    f32 = np.float32
    obs = np.array([r["obs"] for r in records], dtype=f32)
    e_log = np.array([r["e_phi"] for r in records], dtype=f32)
    a_log = np.array([r["action"] for r in records], dtype=f32)
    n, h = obs.shape[0], bundle.history_length
    # the history before step k, newest first: o_{k-1} ... o_{k-h}, the first observation standing in for the past
    # (at step 0 too, as the runtime starts it)
    idx = np.clip(np.arange(n)[:, None] - 1 - np.arange(h)[None], 0, None)  # (n, h)
    # one step at a time, as the runtime ran them (a batch takes other kernels)
    a = np.concatenate([bundle.actor(obs[k:k + 1], e_log[k:k + 1]) for k in range(n)])
    a = np.clip(a, f32(-bundle.clip_actions), f32(bundle.clip_actions))
    e_hist = np.concatenate([bundle.adaptor(obs[idx[k]][None]) for k in range(n)])
    da = np.abs(a - a_log).max(axis=1)
    de = np.abs(e_hist - e_log).max(axis=1)
    de_late = np.concatenate([de[:1], np.abs(e_hist[:-1] - e_log[1:]).max(axis=1)])
    past = np.flatnonzero(da > tol)
    return {"steps": n, "max_action_diff": float(da.max()), "first_action_divergence": int(past[0]) if len(past) else None,
            "max_latent_diff": float(np.minimum(de, de_late).max()),
            "latent_matches_history": float((de <= tol).mean()),
            "latent_matches_previous_history": float((de_late <= tol).mean()), "tol": tol}


def main(argv: list[str] | None = None) -> dict:
    from ftnet import cli

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", help="a deploy.py --log folder (log.json, summary.json)")
    p.add_argument("--policy", default=None, help="the exported policy folder (default: the one the run used)")
    p.add_argument("--tol", type=float, default=1e-5)
    p.add_argument("--backend", default="auto", help="auto (TorchScript where torch is installed, else ONNX), "
                   "torchscript or onnx")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    log = Path(a.log)
    if not (log / "log.json").is_file():
        cli.fail(f"{log} has no log.json (deploy.py --log DIR writes it)")
    policy = a.policy or json.loads((log / "summary.json").read_text()).get("policy")
    if policy is None:
        cli.fail("summary.json names no policy folder: pass --policy DIR")
    out = replay(json.loads((log / "log.json").read_text())["records"], PolicyBundle(policy, a.backend), a.tol)
    out.update(log=str(log), policy=str(policy))
    first = out["first_action_divergence"]
    print(f"[ftnet] replayed {out['steps']} policy steps: actions {'identical within ' + str(a.tol) if first is None else f'diverge from step {first}'}"
          f" (largest difference {out['max_action_diff']:.2e}); E_phi's latent matches the logged history at "
          f"{out['latent_matches_history']:.0%} of steps, one step late at {out['latent_matches_previous_history']:.0%}",
          flush=True)
    cli.write_json(a.json, out)
    return out


if __name__ == "__main__":
    main()
