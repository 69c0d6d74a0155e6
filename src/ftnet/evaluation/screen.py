"""Screening runs side by side on one GPU: the rows of a study, each a task plus reward weights, at several seeds,
trained for the same budget and resumable in chunks.

    python -m ftnet.evaluation.screen --rows paper,none,no_vhip_acc,share5,share5_forms,paper_ramp,paper_noclip,margin --seeds 1 2 --num_envs 4096 \\
        --iterations 500 --logdir /root/runs --time_limit 270 --out $OUT/screen \\
        --train_args "--adaptor_iterations 0"

Every (row, seed) trains in its own ``train.py`` process, all at once (each process is bound by its host thread
launching kernels, so several share a card). A run is the run directories ``<logdir>/<experiment>/*_<row>_s<seed>``;
called again, each resumes its latest checkpoint towards ``--iterations`` PPO iterations and then the adaptor
phase's (the task's ``AdaptorCfg.after_iterations``, or ``--adaptor_iterations`` in ``--train_args``). At
``--time_limit`` seconds every process still running gets SIGTERM, and ``train.py`` saves a checkpoint of its last
finished iteration.

Then ``OUT.json`` holds one record per run (row, seed, task, the reward weights the row sets, iterations done, the
means over its last 20 iterations of ``Gait/*``, ``Episode_Monitor/*``, the tracking reward and the mean reward,
each chunk's wall time, steps per second and card) and ``OUT.tar.gz`` each run's actor-only last checkpoint,
``config.json`` and learning curve (``<row>_s<seed>/``); ``--also_pack 999`` adds each run's actor-only checkpoint
of that iteration (the last before the adaptor phase, whose E_phi the phase then changes). ``--full_checkpoints``
copies each run's whole last checkpoint to ``OUT.<row>_s<seed>.model_<it>.pt`` (about 7 MB), to resume on another
machine from ``<logdir>/<experiment>/<any>_<row>_s<seed>/model_<it>.pt``. ``--pack_only`` writes both from the
logdir without training, e.g. from a second shell while a screen runs. The study itself (why these rows, what they
showed) is in docs/reproduction.md.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

from ftnet.cli import card_name, checkpoint_iteration, command_line
from ftnet.go1 import REPO_ROOT
from ftnet.envs.rewards import weights_by_share

HEURISTIC_TERMS = ("vhip_angle", "vhip_acceleration", "support_polygon_distance")
OFF = {t: 0.0 for t in HEURISTIC_TERMS}

REFERENCE_GAIT = {
    # go1_ft_noheur's four-foot policy (pretrained/go1_ft_noheur/model_999.pt, E_theta latent) in
    # go1_ft's training env, healthy steps: the raw mean of each term per policy step and the tracking reward per
    # second (lin + ang, Table I's weights), from scripts/heuristics/reward_rates.py (docs/results/reward_rates.json, and
    # docs/results/heuristic_calibration.json for the other forms; CPU, 96 worlds x 1000 steps, seed 1). The
    # support-polygon term under a fault is set against its mean over the fault-active steps (it is 0 otherwise).
    "tracking_per_s": 1.443,
    "means": {"vhip_angle": 0.1894, "vhip_acceleration": 37.87, "support_polygon_distance": 0.0792,
              "vhip_angle_deadzone": 0.0994, "vhip_acceleration_abs": 5.210, "support_polygon_distance_fault": 0.0897,
              # scripts/heuristics/reward_rates.py ... --env_task go1_ft --reward support_polygon_margin=1 (2026-12-21, same
              # worlds, steps and seed): a trot's COM is 1.8 cm off the diagonal of its two feet on the mean
              "support_polygon_margin": -0.0182,
              # the same with --reward support_polygon_shortfall=1 (tolerance 0.04 m; CPU, 2026-12-24)
              "support_polygon_shortfall": 0.00733},
}
"""The healthy four-foot gait the paper's rule (Sec. III-A.1) sets weights against."""


def _share(share: float, terms: tuple[str, ...]) -> dict[str, float]:
    return weights_by_share({t: REFERENCE_GAIT["means"][t] for t in terms}, REFERENCE_GAIT["tracking_per_s"], share)


FORMS = ("vhip_angle_deadzone", "vhip_acceleration_abs", "support_polygon_distance_fault")

MARGIN_WEIGHT = 0.05 * REFERENCE_GAIT["tracking_per_s"] / abs(REFERENCE_GAIT["means"]["support_polygon_margin"])
"""The stability margin as a reward (positive weight) of 5 % of tracking in magnitude on the reference gait: the
paper's rule (Sec. III-A.1) for a term that pays for what the other forms penalise."""

ROWS: dict[str, tuple[str, dict[str, float]]] = {
    "paper": ("go1_ft_paper", {}),  # Table I as printed
    "none": ("go1_ft_paper", OFF),  # no heuristic terms (the baseline [29] of Sec. IV-E)
    "no_vhip_acc": ("go1_ft_paper", {"vhip_acceleration": 0.0}),  # Table I without the VHIP acceleration term
    "share5": ("go1_ft_paper", _share(0.05, HEURISTIC_TERMS)),  # Eqs. 3, 4, 6 as printed, each 5 % of tracking
    "share5_forms": ("go1_ft_paper", {**OFF, **_share(0.05, FORMS)}),  # dead zone, |theta_ddot|, SP under a fault
    "paper_ramp": ("go1_ft_paper_ramp", {}),  # Table I, the terms ramped in over iterations 100-300
    "paper_noclip": ("go1_ft_paper_noclip", {}),  # Table I, the total reward not clipped at zero
    # forms that do not reward a narrow base (issue 49): the angle past a dead zone, no theta_ddot^2, and the
    # support polygon's stability margin rewarded (it grows with a wide base where Eq. 6's distance shrinks)
    "margin": ("go1_ft_paper", {**OFF, **_share(0.05, ("vhip_angle_deadzone",)), "support_polygon_margin": MARGIN_WEIGHT}),
    # the second screen (issue 54): the margin's fix, a penalty no gait games (flight and one-foot steps pay the
    # tolerance, a trot within it pays nothing), at 5 % of tracking; ACDR's terms at the screen's budget, the
    # reference; and ACDR trained with legged_gym's heading command, the one change tested against the final deviation
    "shortfall": ("go1_ft_paper", {**OFF, **_share(0.05, ("vhip_angle_deadzone", "support_polygon_shortfall"))}),
    "acdr": ("go1_ft_acdr", {}),
    "acdr_heading": ("go1_ft_acdr_heading", {}),
    # the third screen: ACDR's terms and a penalty on each foot down on a severely failed leg, at ACDR's own weight
    # (a failed foot down all the time doubles what the fault costs), three and ten times it: does it train the
    # paper's walk on three feet after a complete failure, and what does that cost the recovery? On the second
    # screen's acdr (seed 1, its training env) -0.1 would cost 1.4 % of the objective while a fault is in force
    # (docs/results/screen3_penalty_rates.json), so the screen runs -0.3 and -1.0
    "acdr_lift": ("go1_ft_acdr", {"failed_foot_contact": -0.1}),
    "acdr_lift3": ("go1_ft_acdr", {"failed_foot_contact": -0.3}),
    "acdr_lift10": ("go1_ft_acdr", {"failed_foot_contact": -1.0}),
    # the fourth: between the two (-0.5), and -1.0 ramped in over iterations 200-400 (that term alone), after a
    # gait has formed (at -1.0 from the start one seed of two never learned to walk)
    "acdr_lift5": ("go1_ft_acdr", {"failed_foot_contact": -0.5}),
    "acdr_lift10_ramp": ("go1_ft_acdr_liftramp", {}),
}
"""Row name -> (task, reward weights set on top of the task's)."""


def run_dirs(logdir: Path, task, row: str, seed: int) -> list[Path]:
    """The run's chunk directories, oldest first."""
    exp = logdir / task.train.experiment_name
    return sorted(exp.glob(f"*_{row}_s{seed}"), key=lambda p: p.name) if exp.is_dir() else []


def log_path(logdir: Path, row: str, seed: int) -> Path:
    """Where a run's train.py output goes (appended over the chunks; packed with the run)."""
    path = logdir / "screen_logs" / f"{row}_s{seed}.log"
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def last_checkpoint(dirs: list[Path]) -> tuple[Path, int] | None:
    """The highest model_<it>.pt over the run's chunks and its iteration, or None."""
    found = [(checkpoint_iteration(f), f) for d in dirs for f in d.glob("model_*.pt")]
    if not found:
        return None
    it, path = max(found)
    return path, it


def adaptor_phase(task, train_args: str) -> int:
    """The adaptor phase's iterations after PPO: ``--adaptor_iterations N`` in ``train_args``, else the task's
    (``AdaptorCfg.after_iterations``; 0 for a task without an adaptor)."""
    words = shlex.split(train_args)
    for i, w in enumerate(words):
        if w == "--adaptor_iterations" and i + 1 < len(words):
            return int(words[i + 1])
        if w.startswith("--adaptor_iterations="):
            return int(w.split("=", 1)[1])
    adaptor = task.train.adaptor
    return adaptor.after_iterations if adaptor is not None else 0


def train_command(task_name: str, weights: dict[str, float], row: str, seed: int, args, dirs: list[Path],
                  adaptor: int = 0) -> list[str] | None:
    """The train.py command line of one chunk, or None when the run has its iterations: ``args.iterations`` of
    PPO, numbered 0 .. iterations - 1, then ``adaptor`` iterations of the adaptor phase, numbered on from there. A
    run stopped inside the PPO iterations resumes them (the phase follows in the same process); one stopped after
    them resumes the rest of the phase alone (``train.py --adaptor_only``)."""
    cmd = [sys.executable, str(REPO_ROOT / "train.py"), "--task", task_name, "--num_envs", str(args.num_envs),
           "--seed", str(seed), "--logdir", str(args.logdir), "--run_name", f"{row}_s{seed}",
           "--save_interval", str(args.save_interval), *shlex.split(args.train_args)]
    cmd += [f"--reward={t}={w:.6g}" for t, w in weights.items()]
    last = last_checkpoint(dirs)
    if last is None:
        return cmd + ["--max_iterations", str(args.iterations)]
    resume = ["--resume", "--load_run", str(last[0].parent), "--checkpoint", str(last[1])]
    remaining = args.iterations - last[1] - 1
    if remaining > 0:
        return cmd + resume + ["--max_iterations", str(remaining)]
    phase_left = args.iterations + adaptor - last[1] - 1
    if phase_left <= 0:
        return None
    return cmd + resume + ["--adaptor_only", str(phase_left)]


def chunk_summaries(log: Path) -> list[dict]:
    """Each chunk's closing summary from a run's train.py output (its ``[ftnet] done: {...}`` lines, in order):
    iterations, env steps, wall time, steps per second, card."""
    if not log.exists():
        return []
    prefix = "[ftnet] done: "
    return [json.loads(line[len(prefix):]) for line in log.read_text().splitlines() if line.startswith(prefix)]


CHUNK_KEYS = ("card", "date", "num_envs", "last_iteration", "adaptor_only_iterations", "interrupted", "env_steps",
              "wall_time_s", "steps_per_s", "path")
"""What OUT.json keeps of each chunk's summary."""

CURVE_TAGS = ("Gait/", "Episode_Monitor/", "Episode_Reward/tracking", "Train/mean_reward", "Train/mean_episode_length",
              "Episode_Termination/tilt", "Loss/adaptor", "Loss/latent_gap")


def run_record(row: str, seed: int, task, weights: dict[str, float], dirs: list[Path],
               last: tuple[Path, int] | None) -> tuple[dict, dict]:
    """(the run's record for OUT.json, its learning curve over all chunks); ``last``: its last checkpoint."""
    from ftnet.evaluation.collect_result import final_means, learning_curve

    curve: dict[str, dict[int, float]] = {}
    for d in dirs:
        for tag, pts in learning_curve(d).items():
            if tag.startswith(CURVE_TAGS):
                curve.setdefault(tag, {}).update({int(s): v for s, v in pts})
    joined = {t: [[s, v] for s, v in sorted(p.items())] for t, p in curve.items()}
    return ({"row": row, "seed": seed, "task": task.name, "reward_weights_set": weights,
             "last_iteration": last[1] if last else None, "checkpoint": f"{row}_s{seed}/model_{last[1]}.pt" if last else None,
             "final_20_iterations": {k: round(v, 4) for k, v in final_means(joined).items()}}, joined)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rows", required=True, help=f"comma-separated, of: {', '.join(ROWS)}")
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    p.add_argument("--num_envs", type=int, default=4096)
    p.add_argument("--iterations", type=int, default=500)
    p.add_argument("--save_interval", type=int, default=50)
    p.add_argument("--logdir", type=Path, default=Path("logs"))
    p.add_argument("--time_limit", type=float, default=None, help="seconds until SIGTERM (default: none)")
    p.add_argument("--train_args", default="", help="more train.py arguments, one string")
    p.add_argument("--out", type=Path, required=True, help="OUT.json and OUT.tar.gz are written")
    p.add_argument("--dry_run", action="store_true", help="print the command lines only")
    p.add_argument("--pack_only", action="store_true",
                   help="train nothing: write OUT.json and OUT.tar.gz from what the logdir holds (while trainings run)")
    p.add_argument("--full_checkpoints", action="store_true",
                   help="also copy each run's whole last checkpoint (critic, optimiser: resumable elsewhere) beside OUT")
    p.add_argument("--also_pack", type=int, nargs="+", default=[], metavar="IT",
                   help="also pack each run's actor-only checkpoint of these iterations where it has one, e.g. 999: "
                        "the last before the adaptor phase, whose E_phi the phase then changes")
    args = p.parse_args(argv)
    from ftnet.registry import load_task
    from ftnet.learning.runner import policy_checkpoint

    rows = args.rows.split(",")
    unknown = [r for r in rows if r not in ROWS]
    if unknown:
        p.error(f"unknown rows {unknown}; known: {list(ROWS)}")
    runs = [(row, seed, load_task(ROWS[row][0]), ROWS[row][1]) for row in rows for seed in args.seeds]
    t0 = time.monotonic()
    procs = []
    args.out.parent.mkdir(parents=True, exist_ok=True)
    for row, seed, task, weights in ([] if args.pack_only else runs):
        phase = adaptor_phase(task, args.train_args)
        cmd = train_command(task.name, weights, row, seed, args, run_dirs(args.logdir, task, row, seed), phase)
        if cmd is None:
            extra = f" + {phase} of the adaptor phase" if phase else ""
            print(f"[screen] {row}_s{seed}: {args.iterations} iterations{extra} done")
            continue
        print(f"[screen] {row}_s{seed}: {shlex.join(cmd)}", flush=True)
        if not args.dry_run:
            log = open(log_path(args.logdir, row, seed), "a")
            procs.append((row, seed, subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                                      env={**os.environ, "OMP_NUM_THREADS": "1"})))
    if args.dry_run:
        return {}
    while any(pr.poll() is None for *_, pr in procs):
        if args.time_limit is not None and time.monotonic() - t0 > args.time_limit:
            for *_, pr in procs:
                if pr.poll() is None:
                    pr.send_signal(signal.SIGTERM)
            for *_, pr in procs:
                try:
                    pr.wait(timeout=60)
                except subprocess.TimeoutExpired:
                    pr.kill()
            break
        time.sleep(2.0)
    for row, seed, pr in procs:
        print(f"[screen] {row}_s{seed}: train.py exit status {pr.returncode}")
        if pr.returncode not in (0, -signal.SIGTERM):
            print("".join(log_path(args.logdir, row, seed).read_text().splitlines(True)[-15:]))
    records = []
    with tempfile.TemporaryDirectory() as tmp, tarfile.open(args.out.with_suffix(".tar.gz"), "w:gz") as tar:
        for row, seed, task, weights in runs:
            dirs = run_dirs(args.logdir, task, row, seed)
            if not dirs:
                continue
            last = last_checkpoint(dirs)
            rec, curve = run_record(row, seed, task, weights, dirs, last)
            rec["chunks"] = [{k: c.get(k) for k in CHUNK_KEYS} for c in chunk_summaries(log_path(args.logdir, row, seed))]
            records.append(rec)
            name = f"{row}_s{seed}"
            if last is not None:
                tar.add(policy_checkpoint(last[0], Path(tmp) / f"{name}.pt", critic=False), f"{name}/model_{last[1]}.pt")
                if args.full_checkpoints:
                    shutil.copyfile(last[0], args.out.with_name(f"{args.out.name}.{name}.model_{last[1]}.pt"))
            for it in sorted(set(args.also_pack) - {last[1] if last else None}):
                found = [f for d in dirs for f in d.glob(f"model_{it}.pt")]
                if found:
                    tar.add(policy_checkpoint(found[-1], Path(tmp) / f"{name}_{it}.pt", critic=False),
                            f"{name}/model_{it}.pt")
            tar.add(dirs[-1] / "config.json", f"{name}/config.json")
            if log_path(args.logdir, row, seed).exists():
                tar.add(log_path(args.logdir, row, seed), f"{name}/train.log")
            (Path(tmp) / f"{name}_curve.json").write_text(json.dumps(curve, separators=(",", ":")))
            tar.add(Path(tmp) / f"{name}_curve.json", f"{name}/curve.json")
    import torch

    # --pack_only trains nothing, so its --num_envs is only the parser's default: the worlds are the chunks' own.
    chunk_envs = sorted({c["num_envs"] for r in records for c in r["chunks"] if c.get("num_envs")})
    num_envs = (chunk_envs[0] if len(chunk_envs) == 1 else chunk_envs or None) if args.pack_only else args.num_envs
    out = {"card": card_name("cuda" if torch.cuda.is_available() else "cpu"),
           "date": time.strftime("%Y-%m-%d"), "command": command_line("python -m ftnet.evaluation.screen", argv),
           "num_envs": num_envs, "iterations": args.iterations, "seconds": round(time.monotonic() - t0, 1),
           "runs": records}
    args.out.with_suffix(".json").write_text(json.dumps(out, indent=1))
    keys = [f"Gait/duty_{leg}" for leg in ("FR", "FL", "RR", "RL")] + ["Gait/lifted_foot_share",
            "Gait/airborne_share", "Gait/in_phase_share", "Gait/diagonal_share",
            "Gait/foot_x_FR", "Gait/foot_x_FL", "Train/mean_reward", "Episode_Reward/tracking_lin_vel",
            "Episode_Monitor/vhip_acceleration", "Episode_Monitor/failed_foot_contact"]
    print("run | it | " + " | ".join(k.split("/")[1] for k in keys))
    for r in records:
        f = r["final_20_iterations"]
        print(f"{r['row']}_s{r['seed']} | {r['last_iteration']} | " + " | ".join(f"{f.get(k, float('nan')):.3f}" for k in keys))
    return out


if __name__ == "__main__":
    main()
