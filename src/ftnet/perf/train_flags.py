"""The train.py options a GPU benchmark (``python -m ftnet.perf.bench --cuda_graph_ppo --capture_env_step``) found
correct and faster, printed on one line for ``docs/gpu_go1_ft.sh``:

* ``--cuda_graph_ppo`` when GraphPPO was recorded and its losses agree with rsl-rl's PPO on the same rollout
  (relative difference below 1 %) and its training rows beat rsl-rl's own update; with
  ``--cuda_graph_capture_mode M`` when that held only in the capture mode M the benchmark's probe found;
* ``--capture_env_step`` when the recorded env step was recorded, agrees with the eager one over its check (on the
  worlds that did not reset: relative reward difference below 1e-3, or, where two eager envs differ too, at
  every step no more differing worlds than twice the control's plus 1 % of the worlds compared; no done flag
  differing), draws new random numbers at every replay, and every row's replayed step is faster than the eager
  one.

    python -m ftnet.perf.train_flags bench_graph.json
"""

from __future__ import annotations

import json
import sys


def _agrees(check: dict) -> bool:
    """The recorded env step agrees with the eager one: no done flag differs, and the relative reward difference
    is below 1e-3, or, where two eager envs differ too (the GPU's physics is not bit-reproducible), the recorded
    env differs from the eager one in hardly more worlds than the control does, at every step (``per_step``:
    at most twice the control's count plus 1 % of the worlds compared). A recording bug touches every world; a
    contact flipped by the physics' atomics touches one, but moves an observation by its full range, so the
    largest differences are compared (within twice the control's) only by a check that predates the counts."""
    if check["max_done_mismatch"] != 0:
        return False
    if check["max_rel_reward_diff"] < 1e-3:
        return True
    steps = check.get("per_step")
    if not steps:
        return False
    if "worlds" in steps:
        slack = 0.01 * check.get("worlds_compared", 0)
        return all(r <= 2 * c + slack for r, c in zip(steps["worlds"], steps["control_worlds"]))
    return all(r <= 2.0 * c + 1e-5 for key in ("obs", "reward") for r, c in zip(steps[key], steps["control_" + key]))


def train_flags(bench: dict) -> list[str]:
    rows = [r for r in bench.get("rows", []) if r.get("task")]
    flags = []
    ppo = bench.get("graph_ppo_vs_rsl_rl")
    # recorded in the default capture mode, or, that failing, in the probe's first mode that passed the check
    mode = ppo.get("capture_mode_used") if ppo else None
    passed = ppo and (mode or (ppo["captured"] and ppo["max_rel_loss_diff"] < 0.01))
    if (passed and rows and all(r["train_update_s_per_iter"] < r["train_stock_update_s_per_iter"] for r in rows
                                if "train_stock_update_s_per_iter" in r)):
        flags += ["--cuda_graph_ppo"] + (["--cuda_graph_capture_mode", mode] if mode else [])
    checks = bench.get("captured_step_vs_eager", {})
    if (checks and all(c["recorded"] and _agrees(c) and c.get("worlds_compared", 0) > 0
                       and c.get("rng", {}).get("replays_distinct") for c in checks.values())
            and rows and all(r.get("env_captured_steps_per_s", 0.0) > r["env_steps_per_s"] for r in rows)):
        flags.append("--capture_env_step")
    return flags


if __name__ == "__main__":
    with open(sys.argv[1]) as f:
        print(" ".join(train_flags(json.load(f))))
