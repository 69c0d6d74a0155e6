"""Learning curves of several trainings side by side (the paper's Fig. 9, left), from result JSONs that
``ftnet.evaluation.collect_result`` wrote.

    python -m ftnet.evaluation.plot_curves OUT.png NAME=RESULT_JSON [NAME=RESULT_JSON ...] [--tags TAG ...]

One panel per tag (default: mean episode reward, mean episode length, the linear-velocity tracking term), x in
env steps (iteration x num_envs x the task's steps per env and iteration), so trainings with different world counts line up by
samples. A resumed chunk restarts the episode statistics (each world's last finished episode, on the device; the
first episodes to end after the restart are the falls, the 24 s time-outs end only 50 iterations later), so the
episode curves leave a gap of ``--resume_gap`` iterations (default 100) after each chunk boundary rather than draw
that restart as a dip.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ftnet.evaluation.plots import learning_curve_plot
from ftnet.registry import load_task

DEFAULT_TAGS = ("Train/mean_reward", "Train/mean_episode_length", "Episode_Reward/tracking_lin_vel")


def resume_starts(result: dict) -> list[int]:
    """The first iteration of every chunk after the first (``chunks`` of collect_result's JSON)."""
    return [c["last_iteration"] - c["iterations"] + 1 for c in result.get("chunks", [])[1:]]


def curve_by_samples(result: dict, tag: str, resume_gap: int = 100) -> list[list[float]]:
    """[env steps in millions, value] of ``tag``; episode statistics in the ``resume_gap`` iterations after a
    resume become NaN (a gap in the line)."""
    per_iteration = result["num_envs"] * load_task(result["task"]).train.num_steps_per_env / 1e6
    starts = resume_starts(result) if tag.startswith(("Train/", "Episode_")) else []
    return [[it * per_iteration, float("nan") if any(s <= it < s + resume_gap for s in starts) else v]
            for it, v in result["learning_curve"].get(tag, [])]


def main(argv: list[str] | None = None) -> Path:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out")
    p.add_argument("runs", nargs="+", metavar="NAME=RESULT_JSON")
    p.add_argument("--tags", nargs="+", default=list(DEFAULT_TAGS))
    p.add_argument("--resume_gap", type=int, default=100, help="iterations of episode statistics left out after a resume")
    args = p.parse_args(argv)
    curves = {}
    for spec in args.runs:
        name, path = spec.split("=", 1)
        result = json.loads(Path(path).read_text())
        curves[name] = {tag: curve_by_samples(result, tag, args.resume_gap) for tag in args.tags}
    out = learning_curve_plot(curves, args.tags, args.out, xlabel="env steps [M]")
    print(f"wrote {out}")
    return out


if __name__ == "__main__":
    main()
