"""The real-time loop as it runs on a robot's computer: deploy.py in a process of its own (any interpreter, e.g. the
onboard runtime's Python 3.8 without torch), through Unitree's SDK, against the simulated robot in this process, on
127.0.0.1; an operator's remote presses the start chord twice (stand up, then the policy).

    python scripts/deploy/realtime_onboard.py --policy DIR [--python .venv-onboard/bin/python] [--seconds 600] \
        [--fault FR_calf=0.0@300] [--json docs/results/deploy_realtime_onboard.json]

Reports from the run's summary.json and log.json: how it ended, the communication thread's period percentiles,
its longest gap and the periods over 10 ms, the policy's and the adaptor's longest periods, and how it ran (Python,
backend, the collector).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(ROOT / "src"), str(ROOT)]

from ftnet import cli  # noqa: E402
from ftnet.deploy.codec import Remote  # noqa: E402
from ftnet.deploy.runtime import START_CHORD, collector_off  # noqa: E402
from ftnet.deploy.sim_robot import SimRobot, SimRobotServer  # noqa: E402
from ftnet.deploy.transport import free_udp_port  # noqa: E402


def operate(robot: SimRobot, server: SimRobotServer, wait_s: float = 60.0) -> None:
    """The operator: once the runtime's first command came, 2 s for the fresh robot to fold down and lie still, the
    start chord (stand up), 3 s, the chord again (the policy)."""
    t0 = time.monotonic()
    while not any("client" in e for e in server.events) and time.monotonic() - t0 < wait_s:
        time.sleep(0.05)
    for pause in (2.0, 3.0):
        time.sleep(pause)
        robot.press(Remote(frozenset(START_CHORD)))
        time.sleep(0.3)
        robot.press(Remote())


def periods_ms(values: list[float], bound_ms: float | None = None) -> dict:
    """Percentiles of one activity's periods (ms) and, with ``bound_ms``, how many exceeded it."""
    p = np.asarray(values) * 1000.0
    if p.size == 0:
        return {"samples": 0}
    out = {"samples": int(p.size), "p50": float(np.percentile(p, 50)), "p99": float(np.percentile(p, 99)),
           "p99.9": float(np.percentile(p, 99.9)), "max": float(p.max())}
    if bound_ms is not None:
        out[f"over_{bound_ms:g}_ms"] = int((p > bound_ms).sum())
    return out


def one_run(args) -> dict:
    """One deploy.py run against a fresh simulated robot: its figures (the module docstring)."""
    robot = SimRobot()
    server = SimRobotServer(robot, port=free_udp_port()).start()
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [args.python, str(ROOT / "deploy.py"), "--load_run", args.policy, "--robot", "go1", "--robot_ip",
               "127.0.0.1", "--robot_port", str(server.port), "--local_port", str(free_udp_port()), "--cmd", args.cmd,
               "--max_s", f"{args.seconds + 6.5:g}", "--log", tmp, "--no_plot"]
        cmd += [f"--fault={f}" for f in args.fault]
        if args.rt_priority is not None:
            cmd += ["--rt_priority", str(args.rt_priority)]
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                stdin=subprocess.DEVNULL)
        try:
            with collector_off():  # the robot's physics runs in this process
                operate(robot, server)
                stdout, stderr = proc.communicate(timeout=args.seconds + 120.0)
        finally:
            proc.kill()
            server.stop()
        if not (Path(tmp) / "summary.json").is_file():
            cli.fail(f"deploy.py wrote no summary (exit {proc.returncode}):\n{stdout[-1500:]}\n{stderr[-1500:]}")
        s = json.loads((Path(tmp) / "summary.json").read_text())
        periods = json.loads((Path(tmp) / "log.json").read_text())["periods"]
    shown = ["PYTHON", "deploy.py", *cmd[2:]]
    shown[shown.index("--log") + 1] = "LOG"
    return {"deploy_command": " ".join(shown),
            "exit_code": proc.returncode, "ending": s["ending"], "reason": s["reason"], "policy_s": s["policy_s"],
            "fell": s["fell"], "distance_m": s["distance_m"], "safety_events": s["safety_events"],
            "runtime": s["runtime"], "rate_hz": s["rate_hz"], "periods_ms": {k: periods_ms(v, 10.0 if k == "comm" else None) for k, v in periods.items()}}


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", required=True, help="an exported policy folder (deploy.py --load_run accepts it)")
    p.add_argument("--python", default=sys.executable, help="the interpreter that runs deploy.py")
    p.add_argument("--seconds", type=float, default=600.0, help="of policy (--max_s is this plus the stand-up)")
    p.add_argument("--fault", action="append", default=[], help="deploy.py --fault (commanded), e.g. FR_calf=0.0@300")
    p.add_argument("--cmd", default="0.35,0,0")
    p.add_argument("--rt_priority", type=int, default=None)
    p.add_argument("--repeat", type=int, default=1, help="runs, one after the other (each a fresh robot)")
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    runs = [one_run(args) for _ in range(args.repeat)]
    out = {"date": date.today().isoformat(), "card": "cpu", "command": cli.command_line(
        "python scripts/deploy/realtime_onboard.py", argv), "deploy_command": runs[0].pop("deploy_command"),
        **({"runs": runs} if args.repeat > 1 else runs[0])}
    for r in runs:
        r.pop("deploy_command", None)
        c = r["periods_ms"]["comm"]
        print(f"[ftnet] {r['reason']}; Python {r['runtime'].get('python')}, {r['runtime'].get('backend')}; comm "
              f"p50 / p99 / p99.9 / max {c.get('p50', 0):.1f} / {c.get('p99', 0):.1f} / {c.get('p99.9', 0):.1f} / "
              f"{c.get('max', 0):.1f} ms, {c.get('over_10_ms', 0)} of {c['samples']} over 10 ms; policy, adaptor "
              f"longest {r['periods_ms']['policy'].get('max', 0):.0f}, {r['periods_ms']['adaptor'].get('max', 0):.0f} ms",
              flush=True)
    cli.write_json(args.json, out)
    return out


if __name__ == "__main__":
    main()
