"""Assemble a training result JSON from a run directory and a play.py JSON.

    python scripts/collect_result.py RUN_DIR PLAY_JSON OUT_JSON

Reads RUN_DIR/summary.json (written by train.py), the TensorBoard scalars of the run (learning curve, every
iteration) and the play summary, and writes them together with the card and date.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def learning_curve(run_dir: Path, tags: tuple[str, ...]) -> dict[str, list[list[float]]]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    acc.Reload()
    have = set(acc.Tags().get("scalars", []))
    return {t: [[e.step, e.value] for e in acc.Scalars(t)] for t in tags if t in have}


def main(run_dir: str, play_json: str, out_json: str) -> None:
    run = Path(run_dir)
    summary = json.loads((run / "summary.json").read_text())
    play = json.loads(Path(play_json).read_text())["summary"]
    curve = learning_curve(run, ("Train/mean_reward", "Train/mean_episode_length", "Perf/total_fps",
                                 "Episode_Reward/tracking_lin_vel"))
    out = {**summary, "play": play, "learning_curve": curve}
    Path(out_json).write_text(json.dumps(out, indent=1))
    print(json.dumps({k: v for k, v in out.items() if k != "learning_curve"}, indent=1))


if __name__ == "__main__":
    main(*sys.argv[1:4])
