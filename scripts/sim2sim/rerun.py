"""Measure the MuJoCo C side of the committed sim-to-sim tables again with the current ``ftnet.evaluation.sim2sim``
(2026-12-21: a trial recovers only if the robot stays upright, by the evaluation's criteria, at every step after the
recovery window, as the mujoco_warp protocols count it; before, only its last step was checked and only a tilt
past 1.2 rad was a fall).

    python scripts/sim2sim/rerun.py docs/results/sim2sim.json docs/results/fault_zoo_sim2sim.json

Each row is run again with the flags it records (policy, task, terrain, adaptor rate, trial fault, trials, onsets
spread over 0.5 s for the zoo's); its mujoco_warp figures (another file's) are kept. The JSON is rewritten in place,
with the previous MuJoCo C rates under ``mujoco_c_before``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
KEYS = ("SsR", "SsR_ci95", "FTL", "FTL_ci95", "FTL_vx_after", "per_leg")


def export(policy: str, exports: Path) -> Path:
    out = exports / Path(policy).name
    if not (out / "adaptor.pt").is_file():
        subprocess.run([sys.executable, str(ROOT / "play.py"), "--load_run", policy, "--export", str(out), "--steps",
                        "1", "--device", "cpu"], check=True, capture_output=True, cwd=ROOT)
    return out


def run(row: dict, exports: Path, zoo: bool) -> dict:
    cmd = [sys.executable, "-m", "ftnet.evaluation.sim2sim", "--export", str(export(row["policy"], exports)),
           "--task", row["task"], "--trials", str(row["trials"])]
    if zoo:
        cmd += ["--trial_fault", row["trial_fault"], "--onset_spread_s", "0.5"]
    else:
        cmd += ["--adaptor_every", str(row["adaptor_every"])]
        if not row["terrain"].startswith("flat"):
            cmd += ["--terrain", "task"]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT).stdout.strip().splitlines()[-1]
    return json.loads(out)


def main(paths: list[str]) -> None:
    exports = ROOT / "out" / "sim2sim_exports"
    for path in paths:
        table = json.loads(Path(path).read_text())
        zoo = "trial_fault" in table["rows"][0]
        for row in table["rows"]:
            new = run(row, exports, zoo)
            if zoo:
                row["mujoco_c_before"] = {k: row["mujoco_c"][k] for k in ("SsR", "FTL")}
                row["mujoco_c"] = {k: new[k] for k in KEYS}
            else:
                row["mujoco_c_before"] = {k: row[k] for k in ("SsR", "FTL")}
                row.update({k: new[k] for k in KEYS if k in new})
            print(f"{path}: {row['policy']} {row.get('trial_fault', row.get('terrain'))}: SsR "
                  f"{row['mujoco_c_before']['SsR']:.1f} -> {new['SsR']:.1f}, FTL {row['mujoco_c_before']['FTL']:.1f} -> "
                  f"{new['FTL']:.1f}", flush=True)
        table["date"] = date.today().isoformat()
        table["rerun"] = ("python scripts/sim2sim/rerun.py " + " ".join(paths) + ": the MuJoCo C rates with the "
                          "evaluation's criteria at every step after the recovery window (mujoco_c_before: the "
                          "2026-12-18 rates, last step only)")
        Path(path).write_text(json.dumps(table, indent=1))
        print(f"[ftnet] wrote {path}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
