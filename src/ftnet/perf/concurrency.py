"""Trainings side by side on one card: ``train.py`` processes started together, the steps per second they make
together (as ``python -m ftnet.evaluation.screen`` runs a study)."""

from __future__ import annotations

import glob
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


TRAIN_PY = str(Path(__file__).resolve().parents[3] / "train.py")


def bench_concurrent(task_name: str, num_envs: int, device: str, iterations: int, runs: int,
                     train_args: tuple[str, ...] = ()) -> dict:
    """``runs`` trainings of ``task_name`` side by side, each its own ``train.py`` process on ``device`` (a seed
    each, no checkpoints but the last, no adaptor phase): the steps per second they make together."""
    with tempfile.TemporaryDirectory(prefix="ftnet_concurrent_") as logdir:
        procs = []
        for i in range(runs):
            cmd = [sys.executable, TRAIN_PY, "--task", task_name, "--num_envs", str(num_envs), "--device", device,
                   "--max_iterations", str(iterations), "--seed", str(i + 1), "--logdir", logdir, "--run_name",
                   f"c{runs}_{i}", "--save_interval", str(10 ** 9), "--adaptor_iterations", "0", *train_args]
            procs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                          env={**os.environ, "OMP_NUM_THREADS": "1"}))
        t0 = time.perf_counter()
        logs = [pr.communicate()[0] for pr in procs]
        wall = time.perf_counter() - t0
        failed = [(i, pr.returncode) for i, pr in enumerate(procs) if pr.returncode != 0]
        if failed:
            i, rc = failed[0]
            raise RuntimeError(f"concurrent run {i} of {runs} exited {rc}: {logs[i][-800:]}")
        summaries = []
        for i in range(runs):
            (path,) = glob.glob(os.path.join(logdir, "*", f"*_c{runs}_{i}", "summary.json"))
            with open(path) as f:
                summaries.append(json.load(f))
    steps = [s["env_steps"] for s in summaries]
    learn = [s["learn_time_s"] for s in summaries]
    return {"task": task_name, "num_envs": num_envs, "runs": runs, "iterations": iterations,
            "aggregate_steps_per_s": sum(steps) / max(learn),
            "per_run_steps_per_s": [s["steps_per_s"] for s in summaries],
            "learn_time_s": learn, "wall_time_s": wall, "path": summaries[0]["path"]}
