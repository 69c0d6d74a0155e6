"""One table of a screening study: what each run trained on (ftnet.evaluation.screen's JSON) beside how its policy does
(``python -m ftnet.eval`` with the privileged latent E_theta(mu) and with the deployable E_phi).

    python -m ftnet.evaluation.screen_table --screen screen.json --encoder eval_encoder.json --adaptor eval_adaptor.json \\
        --checkpoints docs/results/screen --json docs/results/heuristic_screen.json
    python -m ftnet.evaluation.screen_table --screen screen.json --adaptor eval_with_encoder.json ...

Without ``--encoder``, E_theta(mu)'s rates come from the adaptor evaluation's own ``encoder`` rows (``python -m
ftnet.evaluation.table2 --with_encoder``: one evaluation instead of two, without E_theta's FD and gait).

The eval variants must be named ``<row>_s<seed>`` as screen.py names the runs. Prints the Markdown table (one
line per run, the rows' means under it) and, with ``--json``, writes the runs' figures together.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

LEGS = ("FR", "FL", "RR", "RL")


def run_rows(screen: dict, encoder: dict, adaptor: dict, checkpoints: str) -> list[dict]:
    rows = []
    for r in screen["runs"]:
        name = f"{r['row']}_s{r['seed']}"
        ada = adaptor["variants"].get(name)
        enc = encoder["variants"].get(name) if encoder is not None else (ada or {}).get("encoder")
        if enc is None or ada is None:
            continue
        f = r["final_20_iterations"]
        rows.append({
            "run": name, "row": r["row"], "seed": r["seed"], "task": r["task"],
            "reward_weights_set": r["reward_weights_set"], "iterations": r["last_iteration"] + 1,
            "env_steps": (r["last_iteration"] + 1) * 24 * screen["num_envs"], "num_envs": screen["num_envs"],
            "train_lifted_foot_share": f.get("Gait/lifted_foot_share"),
            "train_duty": {leg: f.get(f"Gait/duty_{leg}") for leg in LEGS},
            "train_vhip_acceleration": f.get("Episode_Monitor/vhip_acceleration"),
            "train_tracking_lin_vel": f.get("Episode_Reward/tracking_lin_vel"),
            "gait_encoder": enc.get("gait"), "gait_adaptor": ada["gait"],
            "encoder": {k: enc[k] for k in ("SsR", "DynR", "FTL", "FD_0.3", "FD_0.1", "per_leg") if k in enc},
            "adaptor": {k: ada[k] for k in ("SsR", "DynR", "FTL", "FD_0.3", "FD_0.1", "per_leg")},
            "checkpoint": f"{checkpoints}/{r['checkpoint']}",
        })
    return rows


def _rates(d: dict) -> str:
    return " / ".join(f"{d[k]:.0f}" for k in ("SsR", "DynR", "FTL"))


def markdown(rows: list[dict]) -> str:
    head = ("| run | iterations | feet in use (E_theta / E_phi) | duty FR / FL / RR / RL (E_phi) | "
            "SsR / DynR / FTL, E_theta [%] | SsR / DynR / FTL, E_phi [%] | FTL by leg, E_phi [%] | "
            "FD 0.3 / 0.1, E_phi [m] |")
    lines = [head, "|" + "---|" * 8]
    for r in rows:
        ga, a = r["gait_adaptor"], r["adaptor"]
        feet_encoder = (r["gait_encoder"] or {}).get("feet_in_use", "-")
        lines.append(
            f"| {r['run']} | {r['iterations']} | {feet_encoder} / {ga['feet_in_use']} | "
            + " / ".join(f"{ga['duty'][leg]:.2f}" for leg in LEGS) + f" | {_rates(r['encoder'])} | {_rates(a)} | "
            + " / ".join(f"{a['per_leg']['FTL'][leg]:.0f}" for leg in LEGS)
            + f" | {a['FD_0.3']:.2f} / {a['FD_0.1']:.2f} |")
    lines += ["", "| row | seeds | feet in use, E_phi (each seed) | SsR / DynR / FTL, E_theta, mean [%] | "
              "SsR / DynR / FTL, E_phi, mean [%] | min leg FTL, E_phi [%] |", "|" + "---|" * 6]
    for row in dict.fromkeys(r["row"] for r in rows):
        rs = [r for r in rows if r["row"] == row]
        mean = lambda lat, k: statistics.mean(r[lat][k] for r in rs)  # noqa: E731
        lines.append(
            f"| {row} | {len(rs)} | " + ", ".join(str(r["gait_adaptor"]["feet_in_use"]) for r in rs) + " | "
            + " / ".join(f"{mean('encoder', k):.0f}" for k in ("SsR", "DynR", "FTL")) + " | "
            + " / ".join(f"{mean('adaptor', k):.0f}" for k in ("SsR", "DynR", "FTL")) + " | "
            + ", ".join(f"{min(r['adaptor']['per_leg']['FTL'].values()):.0f}" for r in rs) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--screen", required=True)
    p.add_argument("--encoder", default=None, help="ftnet.evaluation.table2 --latent encoder's JSON (default: the adaptor "
                                                    "JSON's --with_encoder rows)")
    p.add_argument("--adaptor", required=True)
    p.add_argument("--checkpoints", default="docs/results/screen", help="where the runs' checkpoints are committed")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    load = lambda f: json.loads(Path(f).read_text())  # noqa: E731
    screen, ada = load(a.screen), load(a.adaptor)
    enc = load(a.encoder) if a.encoder else None
    rows = run_rows(screen, enc, ada, a.checkpoints)
    print(markdown(rows))
    if a.json:
        Path(a.json).write_text(json.dumps({"card_training": screen.get("card"), "eval_card": ada.get("card"),
                                            "eval_date": ada.get("date"), "protocol": ada.get("protocol"),
                                            "runs": rows}, indent=1))
    return rows


if __name__ == "__main__":
    main()
