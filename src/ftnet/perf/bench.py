"""Throughput benchmark: raw physics, ``env.step()`` and (optionally) full training iterations.

    python -m ftnet.perf.bench --tasks go1_flat go1_ft --num_envs 1024 4096 8192 --json bench.json

Per task and world count it measures, on one device, in env steps per second at the policy rate (50 Hz):

* ``physics_steps_per_s``: the captured graph of ``decimation`` physics steps alone, joint targets written in place
  (the ceiling for that task's scene: same terrain, per-world gains where the task has faults);
* ``env_steps_per_s``: ``env.step()`` with random actions (physics plus the env's post-processing);
* ``train_steps_per_s`` (with ``--train_iterations``): rsl-rl iterations of collection and PPO update, and where
  their time goes: ``train_collect_s_per_iter`` (physics, env post-processing, act and storage),
  ``train_update_s_per_iter`` (PPO) and ``train_adaptor_s_per_iter`` (E_phi's regression);
* ``ppo_only_ms_per_iter`` (with ``--ppo_only_iterations``): rsl-rl's loop with a trivial env (no physics);

On CUDA the bench times train.py's default path (both graphs below, each checked first; ``--no_cuda_graph`` for the
eager path alone); each row says which in ``"path"``: ``"default"`` (both graphs), ``"eager"``, or ``"partial"``
(one of them, where a check failed). With ``--capture_env_step`` (the default on CUDA) also ``env_captured_steps_per_s`` (the same env replaying its recorded torch part,
:mod:`ftnet.capture`), a check of it against the eager step, and training rows that use it;
with ``--cuda_graph_ppo`` (the default on CUDA) the training rows and the PPO loop use :class:`ftnet.learning.ppo.GraphPPO` (the mini-batch step
as a CUDA graph), and ``ppo_only_stock_ms_per_iter`` and ``train_stock_*`` time rsl-rl's own update in the same
process (the training rows on the same env);

with ``--concurrent 1 2 3 4`` also ``concurrent``: for each count k, k ``train.py`` processes of the first task
and world count started together, ``--concurrent_iterations`` each, as a study runs them side by side
(``ftnet.evaluation.screen``): ``{runs, aggregate_steps_per_s, per_run_steps_per_s, ...}``, the aggregate being all runs'
env steps over the slowest run's learning time (the compile before learning left out);

plus the GPU memory in use and the first-step compile time. Nothing here is asserted: it prints and writes JSON.
"""

from __future__ import annotations

import argparse
import json
import os
from datetime import date

os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")

import torch

from ftnet.cli import card_name, write_json
from ftnet.perf.checks import (compare_captured_step, compare_graph_ppo, compare_matmul_precision, compare_rollout,
                               in_subprocess, probe_graph_ppo)
from ftnet.perf.concurrency import bench_concurrent
from ftnet.perf.ppo_only import bench_ppo_only
from ftnet.perf.training import bench_task


def row_path(cuda_graph_ppo: bool, capture_env_step: bool) -> str:
    """A row's ``"path"``: "default" with both graphs (train.py's default on CUDA), "eager" with neither."""
    return "default" if cuda_graph_ppo and capture_env_step else "partial" if cuda_graph_ppo or capture_env_step \
        else "eager"


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", nargs="*", default=["go1_flat", "go1_ft"], help="tasks to time (none: only the PPO loop)")
    p.add_argument("--num_envs", nargs="+", type=int, default=[1024, 4096, 8192])
    p.add_argument("--steps", type=int, default=200, help="timed policy steps per measurement")
    p.add_argument("--train_iterations", type=int, default=0, help="timed rsl-rl iterations (0: skip)")
    p.add_argument("--ppo_only_iterations", type=int, default=0,
                   help="also time the PPO loop alone with a trivial env, per world count (0: skip)")
    p.add_argument("--cuda_graph_ppo", action="store_true",
                   help="PPO's mini-batch step as a CUDA graph (ftnet.learning.ppo.GraphPPO) in the training rows and the PPO "
                        "loop; rsl-rl's own update is timed beside it in the PPO loop")
    p.add_argument("--capture_env_step", action="store_true",
                   help="also time env.step() replaying its recorded torch part (SimCfg.capture_env_step), check it "
                        "against the eager step, and run the training rows with it")
    p.add_argument("--sim", action="append", default=[], metavar="FIELD=VALUE",
                   help="set a SimCfg field of every task (repeatable), e.g. --sim nconmax=16 --sim njmax=64 "
                        "(sizes from scripts/perf/scene_sizes.py)")
    p.add_argument("--cuda_graph_rollout", action="store_true",
                   help="also time the training rows with each iteration's collection as one recorded graph "
                        "(ftnet.learning.rollout), after checking it against the eager rollout")
    p.add_argument("--profile_iterations", type=int, default=0, metavar="N",
                   help="also run N training iterations under torch.profiler and write, per row, where the GPU time "
                        "goes (ftnet.perf.profiling: per phase busy / idle, physics / matmul / torch kernels, the top "
                        "kernels); 0: skip")
    p.add_argument("--concurrent", nargs="*", type=int, default=[], metavar="K",
                   help="also time K trainings side by side (train.py processes) of the first task and world count, "
                        "for each K given, e.g. 1 2 3 4")
    p.add_argument("--concurrent_iterations", type=int, default=50, help="iterations of each concurrent training")
    p.add_argument("--matmul_precision", nargs="+", default=["highest"], choices=("highest", "high", "medium"),
                   help="float32 matmul precision(s) of the PPO loop and training rows (TrainCfg.matmul_precision; "
                        "'high': TF32 on CUDA); with several, those rows are timed for each, and GraphPPO's losses "
                        "at each are compared with float32's on one rollout")
    p.add_argument("--no_cuda_graph", action="store_true",
                   help="on CUDA, time the eager path only (neither graph; the default times both, eager beside)")
    p.add_argument("--device", default=None)
    p.add_argument("--json", default=None, help="write the results here")
    args = p.parse_args(argv)
    args.capture_mode = "global"  # GraphPPO's capture_error_mode: another only if the default fails and it passes
    args.extra_checks = {}
    device = args.device or ("cuda:0" if torch.cuda.is_available() else "cpu")
    if device == "cpu":
        torch.set_num_threads(1)
    card = card_name(device)
    if args.no_cuda_graph:
        args.cuda_graph_ppo = args.capture_env_step = False
    elif device.startswith("cuda"):  # train.py's default path on CUDA
        args.cuda_graph_ppo = args.capture_env_step = True
    ppo = {}  # the PPO loop alone first: the cheapest figures, kept if the run is cut short
    check = None
    checks: dict = {}
    if args.cuda_graph_ppo:
        # in a fresh process: a failed capture would leave this one's default CUDA generator unusable
        check = in_subprocess(f"compare_graph_ppo({device!r})") if device.startswith("cuda") else \
            compare_graph_ppo(device, num_envs=64)
        print(f"GraphPPO vs rsl-rl's PPO, 3 updates on one rollout: {json.dumps(check)}", flush=True)
        if device.startswith("cuda") and not check.get("captured"):
            check["probe"] = probe_graph_ppo(device)
            passed = [c["capture_mode"] for c in check["probe"] if c.get("captured")
                      and c.get("capture_mode") and c["max_rel_loss_diff"] < 0.01]
            if passed:  # time GraphPPO recorded in the first mode that passed its check
                args.capture_mode = check["capture_mode_used"] = passed[0]
                print(f"GraphPPO recorded in capture mode {passed[0]!r}: the rows below use it", flush=True)
            else:
                args.cuda_graph_ppo = False  # GraphPPO would only run eagerly: time rsl-rl's update alone
                print("GraphPPO's capture failed: the rows below time rsl-rl's own update", flush=True)
        _write(args, card, [], check)
    if args.capture_env_step:
        for task in args.tasks:  # on CUDA in a fresh process, as for GraphPPO
            checks[task] = in_subprocess(f"compare_captured_step({task!r}, {device!r})") \
                if device.startswith("cuda") else compare_captured_step(task, device, num_envs=16)
            print(f"recorded env step vs eager, {task}: {json.dumps(checks[task])}", flush=True)
            _write(args, card, [], check, checks)
        if not all(c.get("recorded") for c in checks.values()):
            args.capture_env_step = False  # the recording failed: time the eager step only
            print("recording env.step failed: the rows below time the eager step", flush=True)
    if args.cuda_graph_rollout:
        rollout_checks = args.extra_checks.setdefault("recorded_rollout_vs_eager", {})
        for task in args.tasks:
            rollout_checks[task] = in_subprocess(f"compare_rollout({task!r}, {device!r})") \
                if device.startswith("cuda") else compare_rollout(task, device, num_envs=4)
            print(f"recorded rollout vs eager, {task}: {json.dumps(rollout_checks[task])}", flush=True)
        if not all(c.get("recorded") for c in rollout_checks.values()):
            args.cuda_graph_rollout = False
            print("recording the rollout failed: no recorded-rollout rows", flush=True)
    for prec in args.matmul_precision[1:] if args.cuda_graph_ppo else ():
        precision_checks = args.extra_checks.setdefault("matmul_precision_vs_highest", {})
        precision_checks[prec] = compare_matmul_precision(device, prec,
                                                          num_envs=4096 if device.startswith("cuda") else 16)
        print(f"GraphPPO at matmul precision {prec!r} vs 'highest': {json.dumps(precision_checks[prec])}",
              flush=True)
    kept_precision = torch.get_float32_matmul_precision()
    for prec in args.matmul_precision:
        torch.set_float32_matmul_precision(prec)
        if args.ppo_only_iterations > 0:
            for n in args.num_envs:
                ppo[prec, n] = {"ppo_only_ms_per_iter": bench_ppo_only(n, device, args.ppo_only_iterations,
                                                                       args.cuda_graph_ppo, args.capture_mode)}
                line = (f"PPO loop alone, trivial env, {n} worlds, matmul precision {prec}: "
                        f"{ppo[prec, n]['ppo_only_ms_per_iter']:.1f} ms per iteration")
                if args.cuda_graph_ppo:
                    ppo[prec, n]["ppo_only_stock_ms_per_iter"] = bench_ppo_only(n, device, args.ppo_only_iterations)
                    line += f" (CUDA graph; rsl-rl's own update: {ppo[prec, n]['ppo_only_stock_ms_per_iter']:.1f})"
                print(line, flush=True)
    rows = []
    print(f"{'task':<16}{'envs':>7}{'physics/s':>13}{'env/s':>13}{'env/phys':>10}{'train/s':>13}{'mem GB':>8}"
          f"{'compile s':>11}")
    for prec, task, n in ((p_, t, n) for p_ in args.matmul_precision for t in args.tasks for n in args.num_envs):
        torch.set_float32_matmul_precision(prec)
        r = bench_task(task, n, device, args.steps, args.train_iterations, args.cuda_graph_ppo,
                       args.capture_env_step, args.capture_mode, tuple(args.sim), args.profile_iterations,
                       args.cuda_graph_rollout)
        r.update(ppo.get((prec, n), {}), cuda_graph_ppo=args.cuda_graph_ppo,
                 capture_env_step=args.capture_env_step, matmul_precision=prec,
                 path=row_path(args.cuda_graph_ppo, args.capture_env_step))
        rows.append(r)
        train = f"{r['train_steps_per_s']:>13.0f}" if "train_steps_per_s" in r else f"{'-':>13}"
        mem = f"{r['gpu_mem_gb']:>8.1f}" if r["gpu_mem_gb"] is not None else f"{'-':>8}"
        print(f"{task:<16}{n:>7}{r['physics_steps_per_s']:>13.0f}{r['env_steps_per_s']:>13.0f}"
              f"{r['env_over_physics']:>10.2f}{train}{mem}{r['compile_s']:>11.1f}", flush=True)
        if "env_captured_steps_per_s" in r:
            print(f"  env.step replaying its recorded step: {r['env_captured_steps_per_s']:.0f} steps/s "
                  f"({r['env_captured_over_physics']:.2f} of physics; recording + 10 steps {r['env_record_s']:.1f} s)",
                  flush=True)
        if "train_steps_per_s" in r:
            print(f"  per iteration: collect {r['train_collect_s_per_iter']:.3f} s, PPO update "
                  f"{r['train_update_s_per_iter']:.3f} s, adaptor {r['train_adaptor_s_per_iter']:.3f} s",
                  flush=True)
        if "train_stock_steps_per_s" in r:
            print(f"  rsl-rl's own update on the same env: {r['train_stock_steps_per_s']:.0f} steps/s, PPO update "
                  f"{r['train_stock_update_s_per_iter']:.3f} s per iteration", flush=True)
        if "train_rollout_steps_per_s" in r:
            print(f"  recorded rollout: {r['train_rollout_steps_per_s']:.0f} steps/s ({r['train_rollout_over_physics']:.2f}"
                  f" of physics), collect {r['train_rollout_collect_s_per_iter']:.3f} s per iteration", flush=True)
        if "profile" in r:
            for phase, f in r["profile"]["phases"].items():
                busy = f"busy {f['busy_s']:.4f} s, idle {f['idle_share']:.0%}, " if f["busy_s"] is not None else ""
                print(f"  profile {phase}: {f['wall_s']:.4f} s per iteration, {busy}"
                      f"{json.dumps({k: round(v, 4) for k, v in f['by_kind_s'].items()})}", flush=True)
        _write(args, card, rows, check, checks)
    torch.set_float32_matmul_precision(kept_precision)
    concurrent = []
    flags = (("--no_cuda_graph",) if args.no_cuda_graph else ()) + tuple(f"--sim={x}" for x in args.sim) + (
        "--matmul_precision", args.matmul_precision[0])
    for k in args.concurrent if args.tasks else ():
        concurrent.append(bench_concurrent(args.tasks[0], args.num_envs[0], device, args.concurrent_iterations, k,
                                           flags))
        c = concurrent[-1]
        print(f"{k} training(s) of {c['task']} side by side, {c['num_envs']} worlds each: "
              f"{c['aggregate_steps_per_s']:.0f} steps/s together", flush=True)
        _write(args, card, rows, check, checks, concurrent)
    if not args.tasks:  # the PPO loop alone: one row per world count
        rows = [{"task": None, "num_envs": n, "device": device, **r, "cuda_graph_ppo": args.cuda_graph_ppo,
                 "matmul_precision": prec, "path": row_path(args.cuda_graph_ppo, args.capture_env_step)}
                for (prec, n), r in ppo.items()]
    return _write(args, card, rows, check, checks, concurrent, final=True)


def _write(args, card: str, rows: list[dict], check: dict | None = None, checks: dict | None = None,
           concurrent: list[dict] | None = None, final: bool = False) -> dict:
    """The JSON so far (written after every row: a run cut short keeps what it measured)."""
    out = {"card": card, "date": date.today().isoformat(), "steps": args.steps, "rows": rows}
    if check is not None:
        out["graph_ppo_vs_rsl_rl"] = check
    if checks:
        out["captured_step_vs_eager"] = checks
    out.update(getattr(args, "extra_checks", {}))  # the recorded rollout's and TF32's checks
    if concurrent:
        out["concurrent"] = concurrent
    write_json(args.json, out, say=final)
    return out


if __name__ == "__main__":
    main()
