"""Assemble a training result JSON from a run directory and a play.py JSON.

    python -m ftnet.evaluation.collect_result RUN_DIR[,RUN_DIR...] PLAY_JSON OUT_JSON     (PLAY_JSON may be "-": no play)

Reads RUN_DIR/summary.json (written by train.py), the TensorBoard scalars of the run (learning curve, every
iteration) and the play summary, and writes them together with the card and date. Several run directories, in
order, are the chunks of one training (each resumed from the previous one's last checkpoint): their curves are
joined and their iterations, env steps and times summed.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


CURVE_PREFIXES = ("Train/", "Loss/", "Adaptor/", "Episode_Monitor/", "Episode_Termination/", "Gait/", "Perf/total_fps",
                  "Episode_Reward/tracking_lin_vel")


def learning_curve(run_dir: Path) -> dict[str, list[list[float]]]:
    """Every iteration's value of the scalars whose tags start with CURVE_PREFIXES."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    acc.Reload()
    tags = [t for t in acc.Tags().get("scalars", []) if t.startswith(CURVE_PREFIXES)]
    return {t: [[e.step, round(e.value, 6)] for e in acc.Scalars(t)] for t in tags}


def final_means(curve: dict[str, list[list[float]]], last: int = 20) -> dict[str, float]:
    """Mean of each scalar over the last ``last`` iterations."""
    return {t: sum(v for _, v in pts[-last:]) / len(pts[-last:]) for t, pts in curve.items() if pts}


def join_chunks(run_dirs: list[Path]) -> tuple[dict, dict[str, list[list[float]]]]:
    """One summary and one learning curve for a training run in chunks (later chunks win where steps overlap)."""
    summaries = [json.loads((r / "summary.json").read_text()) for r in run_dirs]
    summary = dict(summaries[-1])
    for key in ("iterations", "env_steps", "wall_time_s", "learn_time_s"):
        summary[key] = sum(s[key] for s in summaries)
    summary["steps_per_s"] = summary["env_steps"] / summary["learn_time_s"]
    summary["chunks"] = [{"run": r.name, **{k: s.get(k) for k in ("iterations", "last_iteration", "learn_time_s",
                                                                   "wall_time_s", "steps_per_s", "interrupted")}}
                         for r, s in zip(run_dirs, summaries)]
    curve: dict[str, dict[int, float]] = {}
    for r in run_dirs:
        for tag, pts in learning_curve(r).items():
            curve.setdefault(tag, {}).update({int(step): v for step, v in pts})
    return summary, {t: [[s, v] for s, v in sorted(pts.items())] for t, pts in curve.items()}


def dumps(out: dict) -> str:
    """``out`` as indented JSON, except that each learning-curve tag takes one line (a third of the size)."""
    head = json.dumps({k: v for k, v in out.items() if k != "learning_curve"}, indent=1)
    tags = ",\n".join(f"  {json.dumps(t)}: {json.dumps(pts, separators=(',', ':'))}"
                      for t, pts in out["learning_curve"].items())
    return head[:-2] + ',\n "learning_curve": {\n' + tags + "\n }\n}"


def main(run_dir: str, play_json: str, out_json: str) -> None:
    summary, curve = join_chunks([Path(r) for r in run_dir.split(",")])
    play = json.loads(Path(play_json).read_text())["summary"] if play_json != "-" else None
    out = {**summary, "play": play, "final_20_iterations": final_means(curve), "learning_curve": curve}
    Path(out_json).write_text(dumps(out))
    print(json.dumps({k: v for k, v in out.items() if k != "learning_curve"}, indent=1))


if __name__ == "__main__":
    main(*sys.argv[1:4])
