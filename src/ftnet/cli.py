"""What train.py and play.py share: argument parsing, device choice, run directories, checkpoints.

User errors (unknown task, bad arguments, missing runs) exit with status 2 and a message that names the problem.
torch, the tasks and the configs are imported where a function needs them: deploy.py's robot path uses this module
on the robot's own computer (Python 3.8, numpy alone).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING

os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")  # rsl_rl imports GitPython; no git binary is fine

if TYPE_CHECKING:
    from ftnet.config import TaskCfg

CPU_DEFAULT_NUM_ENVS = 16
"""Worlds used on a CPU when --num_envs is not given (mujoco_warp on CPU is single-threaded)."""


def reward_overrides(specs: list[str]) -> dict[str, float]:
    """``--reward`` values, ``["TERM=WEIGHT", ...]`` -> {TERM: WEIGHT}; each TERM a registered reward term of
    :mod:`ftnet.envs.rewards` (else exit 2)."""
    from ftnet.envs.rewards import TERMS

    out = {}
    for spec in specs:
        name, sep, value = spec.partition("=")
        try:
            weight = float(value)
        except ValueError:
            weight = None
        if not sep or weight is None:
            fail(f"--reward must be TERM=WEIGHT, got {spec!r}")
        if name not in TERMS:
            fail(f"--reward: unknown reward term {name!r}; known: {', '.join(sorted(TERMS))}")
        out[name] = weight
    return out


def field_overrides(cfg, specs: list[str], flag: str):
    """The dataclass ``cfg`` with ``["FIELD=VALUE", ...]`` set, for its int and float fields (``--adaptor_fault``
    on a FaultCfg, ``--sim`` on a SimCfg); exit 2 on an unknown field or a value of the wrong kind."""
    import dataclasses

    kinds = {f.name: {"int": int, "float": float}[str(f.type)] for f in dataclasses.fields(cfg)
             if str(f.type) in ("int", "float")}
    out = {}
    for spec in specs:
        name, sep, value = spec.partition("=")
        if not sep or name not in kinds:
            fail(f"{flag} must be FIELD=VALUE with FIELD one of {', '.join(sorted(kinds))}, got {spec!r}")
        try:
            out[name] = kinds[name](value)
        except ValueError:
            fail(f"{flag}: {value!r} is not a{'n int' if kinds[name] is int else ' number'} ({spec!r})")
    return dataclasses.replace(cfg, **out)


def with_reward_weights(env_cfg, weights: dict[str, float]):
    """``env_cfg`` (an EnvCfg) with these reward weights set (they win over the task's and its heuristic
    variant's, :meth:`ftnet.config.RewardsCfg.all_weights`)."""
    if not weights:
        return env_cfg
    r = env_cfg.rewards
    return dataclasses.replace(env_cfg, rewards=dataclasses.replace(r, weights={**r.weights, **weights}))


def parse_cmd(text: str) -> tuple[float, float, float]:
    """``--cmd vx,vy,wz`` (m/s, m/s, rad/s); exit 2 on anything else."""
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) != 3:
        fail(f"--cmd must be three numbers vx,vy,wz (m/s, m/s, rad/s), got {text!r}")
    return vals  # type: ignore[return-value]


def fail(message: str) -> "NoReturn":  # noqa: F821
    """Print ``message`` and exit with status 2 (a user error)."""
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)


def add_common_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--task", default=None,
                   help="task name, a module in tasks/ (default: go1_flat; with --load_run DIR, the task the "
                        "checkpoint was trained on)")
    p.add_argument("--num_envs", type=int, default=None, help="number of parallel worlds")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: the task's)")
    p.add_argument("--device", default=None, help="torch/warp device: cuda:0 when available, else cpu")
    p.add_argument("--logdir", default="logs", help="root of the run directories (default: logs/)")
    p.add_argument("--load_run", default=None, help="run to load: a run name, a path, or 'latest'")
    p.add_argument("--checkpoint", type=int, default=-1, help="iteration of model_<it>.pt to load (-1: last)")
    p.add_argument("--headless", action="store_true", help="accepted for legged_gym compatibility (always headless)")


def resolve_task(name: str) -> TaskCfg:
    from ftnet.registry import UnknownTaskError, load_task
    try:
        return load_task(name)
    except UnknownTaskError as e:
        fail(str(e))


def resolve_device(device: str | None) -> str:
    """The requested device, or cuda:0 when CUDA is available, else cpu."""
    import torch
    if device is None:
        return "cuda:0" if torch.cuda.is_available() else "cpu"
    try:
        dev = torch.device(device)
    except RuntimeError:
        fail(f"unknown device {device!r}: use cpu or cuda[:N]")
    if dev.type == "cuda":
        if not torch.cuda.is_available():
            fail(f"device {device!r} requested but CUDA is not available on this machine; use --device cpu")
        if dev.index is not None and dev.index >= torch.cuda.device_count():
            fail(f"device {device!r} does not exist ({torch.cuda.device_count()} CUDA device(s))")
        return f"cuda:{dev.index or 0}"
    if dev.type != "cpu":
        fail(f"unsupported device {device!r}: use cpu or cuda[:N]")
    return "cpu"


def resolve_num_envs(num_envs: int | None, task: TaskCfg, device: str) -> int:
    if num_envs is not None:
        if num_envs < 1:
            fail(f"--num_envs must be at least 1, got {num_envs}")
        return num_envs
    if device == "cpu":
        print(
            f"note: running on the CPU with {CPU_DEFAULT_NUM_ENVS} worlds (mujoco_warp on CPU is single-threaded); "
            f"the task's {task.env.num_envs} worlds are meant for a GPU. Set --num_envs to change this."
        )
        return CPU_DEFAULT_NUM_ENVS
    return task.env.num_envs


MATMUL_PRECISIONS = ("highest", "high", "medium")
"""``torch.set_float32_matmul_precision``'s settings (``TrainCfg.matmul_precision``)."""


def setup_torch(device: str, matmul_precision: str = "highest") -> None:
    """One thread on the CPU; float32 matmuls at ``matmul_precision`` ("high": TF32 on CUDA)."""
    import torch
    if device == "cpu":
        torch.set_num_threads(1)  # measured ~9x faster than the default on 2 cores for these small networks
    if matmul_precision not in MATMUL_PRECISIONS:
        raise ValueError(f"matmul_precision must be one of {MATMUL_PRECISIONS}, got {matmul_precision!r}")
    torch.set_float32_matmul_precision(matmul_precision)


def experiment_dir(logdir: str, task: TaskCfg) -> Path:
    return Path(logdir) / task.train.experiment_name


def list_runs(exp_dir: Path) -> list[Path]:
    """Run directories of an experiment, oldest first (names start with a timestamp)."""
    if not exp_dir.is_dir():
        return []
    return sorted(p for p in exp_dir.iterdir() if p.is_dir() and list(p.glob("model_*.pt")))


def looks_like_path(text: str) -> bool:
    """Whether a --load_run / --variant value is meant as a directory (it names one: a separator, or . / ..), not
    a run name."""
    return "/" in text or os.sep in text or text.startswith(".")


def fail_missing_path(text: str) -> "NoReturn":  # noqa: F821
    """Exit 2: the directory ``text`` does not exist; list what its parent holds (e.g. pretrained/'s policies)."""
    parent = Path(text).parent
    held = sorted(d.name for d in parent.iterdir() if d.is_dir()) if parent.is_dir() else []
    fail(f"{text} does not exist" + (f"; {parent}/ holds: {', '.join(held)}" if held else
                                      f" (nor does {parent})" if str(parent) not in ("", ".") else ""))


def resolve_run(load_run: str | None, exp_dir: Path) -> Path:
    """A run directory from a run name, a path, or 'latest' (the default)."""
    runs = list_runs(exp_dir)
    if load_run is None or load_run == "latest":
        if not runs:
            fail(f"no runs with checkpoints in {exp_dir}; train first (python train.py --task ...)")
        return runs[-1]
    path = Path(load_run)
    if path.is_dir():
        return path
    if looks_like_path(load_run):
        fail_missing_path(load_run)
    matches = [r for r in runs if r.name == load_run or r.name.endswith("_" + load_run)]
    if len(matches) >= 1:
        return matches[-1]
    known = ", ".join(r.name for r in runs) or "(none)"
    fail(f"run {load_run!r} not found in {exp_dir}; runs there: {known}")


def checkpoint_iteration(path: Path) -> int:
    m = re.fullmatch(r"model_(\d+)\.pt", path.name)
    return int(m.group(1)) if m else -1


def resolve_checkpoint(run_dir: Path, checkpoint: int) -> Path:
    """model_<checkpoint>.pt in run_dir, or the highest iteration when checkpoint is -1."""
    models = sorted(run_dir.glob("model_*.pt"), key=checkpoint_iteration)
    if not models:
        fail(f"no model_*.pt checkpoints in {run_dir}")
    if checkpoint == -1:
        return models[-1]
    path = run_dir / f"model_{checkpoint}.pt"
    if not path.is_file():
        its = ", ".join(str(checkpoint_iteration(m)) for m in models)
        fail(f"checkpoint {path} not found; iterations there: {its}")
    return path


def checkpoint_task(path: Path) -> str | None:
    """The task a checkpoint was trained on (its "task" entry), or None."""
    import torch
    try:
        loaded = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # a truncated or foreign file: say which
        fail(f"{path} is not a readable checkpoint ({type(e).__name__}: {e})")
    return loaded.get("task") if isinstance(loaded, dict) else None


def checkpoint_seed(path: Path) -> int | None:
    """The seed a checkpoint was trained with: its "seed" entry, else the ``config.json`` that train.py wrote
    beside it (``env.seed``), else None."""
    import torch
    loaded = torch.load(path, map_location="cpu", weights_only=False)
    if isinstance(loaded, dict) and loaded.get("seed") is not None:
        return int(loaded["seed"])
    config = Path(path).parent / "config.json"
    if config.is_file():
        seed = json.loads(config.read_text()).get("env", {}).get("seed")
        return None if seed is None else int(seed)
    return None


def task_and_checkpoint(task_name: str | None, load_run: str | None, logdir: str, checkpoint: int,
                        default_task: str = "go1_flat") -> tuple[TaskCfg, Path]:
    """The task and checkpoint that play and evaluation load. ``load_run`` is a run name or 'latest' under
    ``logdir`` (the task's experiment), or a directory such as ``pretrained/go1_ft``; given a directory and no
    ``task_name``, the task is the one its checkpoint was trained on. A task that does not match the checkpoint's
    is refused later, when the checkpoint is loaded (exit 2)."""
    if task_name is None and load_run is not None and Path(load_run).is_dir():
        ckpt = resolve_checkpoint(Path(load_run), checkpoint)
        trained_on = checkpoint_task(ckpt)
        if trained_on is None:
            fail(f"{ckpt} does not name its task; give --task")
        return resolve_task(trained_on), ckpt
    task = resolve_task(task_name or default_task)
    return task, resolve_checkpoint(resolve_run(load_run, experiment_dir(logdir, task)), checkpoint)


def card_name(device: str) -> str:
    """The card a figure was measured on, for its JSON: the CUDA device's name, or "cpu"."""
    import torch
    return torch.cuda.get_device_name(device) if device.startswith("cuda") else "cpu"


def command_line(program: str, argv: list[str] | None = None) -> str:
    """The command a result JSON records: ``program`` (e.g. "python -m ftnet.eval") and its arguments (``argv``,
    else this process's), shell-quoted."""
    import shlex

    return shlex.join([*program.split(), *(sys.argv[1:] if argv is None else argv)])


def write_json(path: str | None, out: dict, say: bool = True) -> None:
    """Write a script's figures to ``path`` (its ``--json``), if one was given, and say where (``say``)."""
    if path:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(json.dumps(out, indent=1))
        if say:
            print(f"[ftnet] wrote {path}", flush=True)


def write_results(path: str | Path, out: dict, markdown: str) -> dict:
    """A command's results as ``path``.json and its tables as ``path``.md (printed too, then where they went);
    returns ``out``."""
    path = Path(path)
    write_json(str(path.with_suffix(".json")), out, say=False)
    path.with_suffix(".md").write_text(markdown)
    print(markdown)
    print(f"[ftnet] wrote {path.with_suffix('.md')} and {path.with_suffix('.json')}", flush=True)
    return out


class Progress:
    """How far a long command is: on a terminal a tqdm bar with the time left, otherwise (a log, CI) one line per
    finished block with the time so far and left. ``done(label)`` after each of ``total`` blocks; the time left is
    the mean block's time so far times the blocks left."""

    def __init__(self, total: int, desc: str, stream=None) -> None:
        import time

        self.total, self.desc, self.count = total, desc, 0
        self.stream = stream or sys.stderr
        self._clock, self._t0 = time.monotonic, time.monotonic()
        self._bar = None
        if self.stream.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=desc, unit="block", file=self.stream, dynamic_ncols=True)

    def done(self, label: str) -> None:
        self.count += 1
        if self._bar is not None:
            self._bar.set_postfix_str(label, refresh=False)
            self._bar.update(1)
            return
        spent = self._clock() - self._t0
        left = spent / self.count * (self.total - self.count)
        print(f"[ftnet] {self.desc}: {self.count}/{self.total} {label} done, {spent:.0f} s so far, about {left:.0f} s "
              "left", file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
