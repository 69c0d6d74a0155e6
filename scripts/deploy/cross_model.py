"""Rehearsal on a robot that is not the training model: every committed FT-Net policy in MuJoCo C on the project's
model and on the menagerie variant (``ftnet.envs.scene.MODEL_VARIANTS``), healthy and through a complete calf
failure of each leg.

    python scripts/deploy/cross_model.py --trials 32 --json docs/results/cross_model.json

Per policy and model: the healthy walk (10 s at 0.35 m/s from the standing pose: mean forward speed, fell) and the
sim-to-sim trials (``ftnet.evaluation.sim2sim``: ``--trials`` cycling the failed calf over FR, FL, RR, RL, onsets
spread over 0.5 s after 2 s; SsR standing, FTL walking, per leg), with the evaluation's criteria (upright: trunk
at least 0.18 m up, tilt at most 0.6 rad, not lying on the ground). Each policy is exported first
(``play.py --export``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import time
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(ROOT / "src"), str(ROOT)]

POLICIES = ("go1_ft", "go1_ft_s2", "go1_ft_4096x2000", "go1_ft_noheur", "go1_ft_gcpo", "go1_ft_acdr",
            "go1_ft_encnetparam")


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policies", nargs="+", default=list(POLICIES))
    p.add_argument("--models", nargs="+", default=["ftnet", "menagerie"])
    p.add_argument("--trials", type=int, default=32)
    p.add_argument("--exports", default="out/cross_model", help="where the exported policies go")
    p.add_argument("--json", required=True)
    a = p.parse_args(argv)
    import torch

    from ftnet import cli
    from ftnet.evaluation.protocols import EvalCfg
    from ftnet.evaluation.sim2sim import Sim2Sim, run_fell

    torch.set_num_threads(1)
    rows = []
    for name in a.policies:
        export = Path(a.exports) / name
        if not (export / "adaptor.pt").is_file():
            subprocess.run([sys.executable, str(ROOT / "play.py"), "--load_run", f"pretrained/{name}", "--export",
                            str(export), "--steps", "1", "--device", "cpu"], check=True, capture_output=True)
        task = cli.resolve_task(cli.checkpoint_task(cli.resolve_checkpoint(ROOT / "pretrained" / name, -1)))
        for model in a.models:
            t0 = time.monotonic()
            flat = dataclasses.replace(task, env=dataclasses.replace(
                task.env, terrain=dataclasses.replace(task.env.terrain, kind="flat")))
            healthy = Sim2Sim(export, flat, model=model).run(10.0, (0.35, 0.0, 0.0), [])
            after = [r["vx"] for r in healthy if r["t"] > 2.0]
            out = json.loads(subprocess.run(
                [sys.executable, "-m", "ftnet.evaluation.sim2sim", "--export", str(export), "--task", task.name,
                 "--trials", str(a.trials), "--onset_spread_s", "0.5", "--model", model],
                check=True, capture_output=True, text=True, cwd=ROOT).stdout.strip().splitlines()[-1])
            rows.append({"policy": f"pretrained/{name}", "task": task.name, "model": model,
                         "healthy_vx": sum(after) / len(after), "healthy_fell": run_fell(healthy, EvalCfg()),
                         **{k: out[k] for k in ("SsR", "SsR_ci95", "FTL", "FTL_ci95", "FTL_vx_after", "per_leg",
                                                 "trials")}, "seconds": time.monotonic() - t0})
            r = rows[-1]
            print(f"{name} on {model}: healthy {r['healthy_vx']:.2f} m/s, SsR {r['SsR']:.0f} %, FTL {r['FTL']:.0f} % "
                  f"(FR {r['per_leg']['FTL']['FR']:.0f}, FL {r['per_leg']['FTL']['FL']:.0f}, RR "
                  f"{r['per_leg']['FTL']['RR']:.0f}, RL {r['per_leg']['FTL']['RL']:.0f})", flush=True)
    result = {"date": date.today().isoformat(), "card": "cpu (MuJoCo C)",
              "command": cli.command_line("python scripts/deploy/cross_model.py", argv), "rows": rows}
    cli.write_json(a.json, result)
    return result


if __name__ == "__main__":
    main()
