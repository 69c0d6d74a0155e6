"""The arithmetic of one training iteration, counted: is the learning side bound by launches or by float32 FLOPs?

    python scripts/perf/ppo_flops.py --task go1_ft --num_envs 4096 8192 --bench docs/results/bench_graph_h100_s9.json \
        --json docs/results/ppo_flops.json

Counts, with ``torch.utils.flop_counter`` on the CPU (the count does not depend on the device), the matmul FLOPs
of the task's own models at each world count (rsl-rl's 24 steps x N samples per iteration):

* ``act``: one rollout step's forward of pi (with E_theta) and the critic on N observations, times 24;
* ``ppo``: one GraphPPO mini-batch step (forward, backward) on 24 N / num_mini_batches samples, times the
  mini-batches and epochs of one update (rsl-rl's 5 x 4 for go1_ft);
* ``adaptor``: one mini-batch of E_phi's regression (E_theta's target, E_phi's forward and backward), times its
  mini-batches and epochs;
* ``env_step_ops``: the aten ops of the env step's torch part after the physics (what ``SimCfg.capture_env_step``
  records), and how many of them are not views (each of those is a kernel on the GPU), for the other side of the
  question: a part of many small kernels is bound by their count, not by arithmetic.

With ``--bench`` (a ``python -m ftnet.perf.bench`` JSON measured on a card with both graphs) it divides each phase's
count by the measured time of that phase (``train_update_s_per_iter``, ``train_adaptor_s_per_iter``): the rate
the card reached. Against the card's float32 peak (``PEAK_TFLOPS``) a rate near it says the phase is bound by
arithmetic, and TF32 (``TrainCfg.matmul_precision = "high"``) is what can make it faster; a rate far below says
launches or memory. Nothing here is asserted: it writes JSON with the command and date.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import json
import sys
from datetime import date
from pathlib import Path

import torch
from torch.utils.flop_counter import FlopCounterMode

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "src"))

from ftnet import cli  # noqa: E402

PEAK_TFLOPS = {
    # dense, without sparsity, from NVIDIA's H100 and H200 datasheets (SXM): float32 on CUDA cores, TF32 on tensor
    # cores
    "NVIDIA H100 80GB HBM3": {"fp32": 67.0, "tf32": 494.7},
    "NVIDIA H200": {"fp32": 67.0, "tf32": 494.7},
}


def _flops(fn) -> int:
    with FlopCounterMode(display=False) as counter:
        fn()
    return counter.get_total_flops()


def count(task_name: str, num_envs: int) -> dict:
    """FLOPs per iteration of each learning phase of ``task_name`` at ``num_envs`` worlds (see the module doc)."""
    from tensordict import TensorDict

    from ftnet.envs.env import Go1Env
    from ftnet.learning.runner import FTNetRunner

    task = cli.resolve_task(task_name)
    env = Go1Env(dataclasses.replace(task.env, num_envs=2), "cpu")  # only for the observation groups' shapes
    cfg = task.train.to_rsl_rl()
    with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the models
        runner = FTNetRunner(env, cfg, log_dir=None, device="cpu", task_name=task.name)
    alg = runner.alg
    obs = env.get_observations()
    steps = cfg["num_steps_per_env"]
    ppo_cfg = cfg["algorithm"]

    def batch(n: int):
        return TensorDict({k: v[:1].expand(n, *v.shape[1:]).clone() for k, v in obs.items()}, batch_size=[n])

    rollout = batch(num_envs)

    def act() -> None:
        with torch.no_grad():
            alg.actor(rollout, stochastic_output=True)
            alg.critic(rollout)

    mb = steps * num_envs // ppo_cfg["num_mini_batches"]
    mini = batch(mb)
    actions = torch.zeros(mb, env.num_actions)

    def ppo_step() -> None:
        alg.actor(mini, stochastic_output=True)
        log_prob = alg.actor.get_output_log_prob(actions)
        (log_prob.mean() + alg.critic(mini).mean() + alg.actor.output_entropy.mean()).backward()

    from ftnet.capture import _Recorder

    with torch.inference_mode():
        env.step(torch.zeros(2, env.num_actions))  # every state attribute exists after one step
        env.sim.step()
        recorder = _Recorder()
        with recorder:
            env._post_physics_step()
    kernels = sum(not func.is_view for func, *_ in recorder.ops)
    out = {"task": task.name, "env_step_ops": len(recorder.ops), "env_step_kernels": kernels, "num_envs": num_envs, "samples_per_iteration": steps * num_envs,
           "act_gflop": steps * _flops(act) / 1e9,
           "ppo_mini_batch_samples": mb,
           "ppo_gflop": ppo_cfg["num_learning_epochs"] * ppo_cfg["num_mini_batches"] * _flops(ppo_step) / 1e9}
    if runner.is_ftnet:
        actor = alg._raw_actor
        amb = steps * num_envs // alg.adaptor_mini_batches
        amini = batch(amb)

        def adaptor_step() -> None:
            with torch.no_grad():
                target = actor.encoder_latent(amini)
            torch.nn.functional.mse_loss(actor.adaptor_latent(amini), target).backward()

        out["adaptor_gflop"] = alg.adaptor_epochs * alg.adaptor_mini_batches * _flops(adaptor_step) / 1e9
    return out


def measured(row: dict, bench: dict, source: str) -> list[dict]:
    """The rates (TFLOP/s) that ``bench``'s measured phase times imply for ``row``'s phases, one per matching
    bench row (GraphPPO's rows and rsl-rl's own update beside them), with the card's peaks."""
    out = []
    for r in bench["rows"]:
        if r.get("task") != row["task"] or r.get("num_envs") != row["num_envs"]:
            continue
        for prefix, update in (("train_", "GraphPPO" if r.get("cuda_graph_ppo") else "rsl-rl"),
                               ("train_stock_", "rsl-rl")):
            if f"{prefix}update_s_per_iter" not in r:
                continue
            m = {"card": bench["card"], "date": bench["date"], "bench": source, "update": update,
                 "matmul_precision": r.get("matmul_precision", "highest"),
                 "ppo_update_s": r[f"{prefix}update_s_per_iter"],
                 "ppo_tflop_per_s": row["ppo_gflop"] / 1e3 / r[f"{prefix}update_s_per_iter"]}
            if "adaptor_gflop" in row and r.get(f"{prefix}adaptor_s_per_iter"):
                m["adaptor_s"] = r[f"{prefix}adaptor_s_per_iter"]
                m["adaptor_tflop_per_s"] = row["adaptor_gflop"] / 1e3 / m["adaptor_s"]
            peak = PEAK_TFLOPS.get(bench["card"])
            if peak:
                m["ppo_share_of_fp32_peak"] = m["ppo_tflop_per_s"] / peak["fp32"]
                m["peak_tflop_per_s"] = peak
            out.append(m)
    return out


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="go1_ft")
    p.add_argument("--num_envs", nargs="+", type=int, default=[4096, 8192])
    p.add_argument("--bench", action="append", default=[], help="a bench JSON measured on a card (repeatable)")
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    cli.setup_torch("cpu")
    benches = [json.loads(Path(b).read_text()) for b in args.bench]
    rows = []
    for n in args.num_envs:
        r = count(args.task, n)
        r["measured"] = [m for path, b in zip(args.bench, benches) for m in measured(r, b, path)]
        rows.append(r)
        print(f"{args.task} {n} worlds per iteration: act {r['act_gflop']:.0f} GFLOP, PPO update {r['ppo_gflop']:.0f}"
              f" GFLOP, adaptor {r.get('adaptor_gflop', 0):.0f} GFLOP; env step after the physics: {r['env_step_ops']} "
              f"aten ops, {r['env_step_kernels']} of them kernels", flush=True)
        for m in r["measured"]:
            print(f"  {m['card']} ({m['date']}), {m['update']}, {m['matmul_precision']}: PPO update "
                  f"{m['ppo_update_s']:.3f} s = {m['ppo_tflop_per_s']:.1f} TFLOP/s"
                  f" ({m.get('ppo_share_of_fp32_peak', float('nan')):.0%} of the float32 peak)", flush=True)
    out = {"date": date.today().isoformat(), "counted_on": "cpu", "command": cli.command_line("scripts/perf/ppo_flops.py",
                                                                                           argv), "rows": rows}
    cli.write_json(args.json, out)
    return out


if __name__ == "__main__":
    main()
