"""What the deployment does on a bad network: each impairment of :mod:`ftnet.deploy.impair` between deploy.py's
runtime and the simulated robot, real time, on loopback.

    python scripts/deploy/impairments.py [--policy DIR] [--seconds 4] [--json docs/results/deploy_impairments.json]

Each row: the robot stands up and walks ``--seconds`` at 0.35 m/s through the impaired line; reported are how it
ended (walked, or damped by which rule), the datagrams the proxy dropped or corrupted, the states the runtime
dropped for a bad CRC or as overtaken, its longest command gap, and whether every command it sent was safe (the
held targets within the SDK's joint limits, or between the limit and a joint itself past it; the gains at most the
nominal ones; no feed-forward torque), and if not, the first that was not.

The simulated robot (``python -m ftnet.deploy.sim_robot``) and the line (``python -m ftnet.deploy.impair``) each run
in a process of their own, as they are outside the runtime's process on a real Go1 (:mod:`ftnet.deploy.served`
says why that matters on a small machine).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from datetime import date
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(ROOT / "src"), str(ROOT)]

from ftnet import cli, go1  # noqa: E402
from ftnet.deploy.impair import Impairment, ImpairedProxy  # noqa: E402
from ftnet.deploy.runtime import Controller, DeployCfg, PolicyBundle, outcome, run_realtime, summary  # noqa: E402
from ftnet.deploy.safety import SDK_JOINT_HIGH, SDK_JOINT_LOW  # noqa: E402
from ftnet.deploy.served import Served  # noqa: E402
from ftnet.deploy.sim_robot import SimRobot, SimRobotServer  # noqa: E402
from ftnet.deploy.transport import UdpLink  # noqa: E402

ROWS = {
    "none": Impairment(),
    "delay 5 ms": Impairment(delay_s=0.005),
    "jitter 0-5 ms (reorders)": Impairment(jitter_s=0.005),
    "loss 10 %": Impairment(loss=0.10),
    "bad CRC, bursts of 20 a second": Impairment(crc_burst=20, crc_burst_every_s=1.0),
    "outage 0.3 s while walking": Impairment(outage_at_s=4.0, outage_s=0.3),
}
"""The impairments, by name."""


class Recording:
    """A link that keeps every command it sends, with the joint angles of the state it was made from (``state_of``:
    the controller's newest state, set once the controller exists)."""

    def __init__(self, link) -> None:
        self.link, self.sent, self.q_at_send, self.state_of = link, [], [], lambda: None

    def recv(self):
        return self.link.recv()

    def send(self, cmd) -> None:
        st = self.state_of()
        self.sent.append(cmd)
        self.q_at_send.append(None if st is None else np.array(st.q[:12]))
        self.link.send(cmd)

    @property
    def bad_packets(self) -> int:
        return self.link.bad_packets

    def close(self) -> None:
        self.link.close()


def unsafe(cmds, q_at_send, kp_nominal: np.ndarray) -> str | None:
    """The first command that is not safe, and why (None: every one is): wherever a gain holds a joint, its target
    within the SDK's limits, or, for a joint itself past them, between the limit and the joint (never further out:
    ``ftnet.deploy.safety.clamp_targets``); gains at most nominal; no torque."""
    for i, (c, q) in enumerate(zip(cmds, q_at_send)):
        held = c.kp[:12] > 0
        t = c.q[:12]
        low = SDK_JOINT_LOW if q is None else np.minimum(SDK_JOINT_LOW, q)
        high = SDK_JOINT_HIGH if q is None else np.maximum(SDK_JOINT_HIGH, q)
        out = held & ((t < low - 1e-6) | (t > high + 1e-6))
        if np.any(out):
            j = int(np.flatnonzero(out)[0])
            at = "" if q is None else f", the joint at {q[j]:.4f}"
            return (f"command {i} of {len(cmds)}: joint {j} held (Kp {c.kp[j]:g}) at {t[j]:.4f} rad, outside the "
                    f"SDK's [{SDK_JOINT_LOW[j]:.4f}, {SDK_JOINT_HIGH[j]:.4f}]{at}")
        if np.any(c.kp[:12] > kp_nominal + 1e-9):
            return f"command {i} of {len(cmds)}: Kp {np.round(c.kp[:12], 3).tolist()} above nominal"
        if np.any(c.tau[:12] != 0.0):
            return f"command {i} of {len(cmds)}: feed-forward torque {np.round(c.tau[:12], 3).tolist()}"
    return None


def line_args(imp: Impairment) -> list[str]:
    """``python -m ftnet.deploy.impair``'s flags for ``imp``."""
    return [a for f in dataclasses.fields(imp) if getattr(imp, f.name) is not None
            for a in (f"--{f.name}", str(getattr(imp, f.name)))]


def run_row(bundle: PolicyBundle, imp: Impairment, seconds: float, robot_port: int, threads: bool = False) -> dict:
    """One row: the simulated robot already listening on ``robot_port`` (it gives each new client a fresh robot), the
    impaired line in front of it a process of its own (``threads``: a thread of this one), the runtime here."""
    line = ImpairedProxy(robot_port, imp).start() if threads else Served("ftnet.deploy.impair", "--to",
                                                                         str(robot_port), *line_args(imp))
    link = Recording(UdpLink("127.0.0.1", line.port))
    ctrl = Controller(bundle, DeployCfg(), (0.35, 0.0, 0.0), duration=seconds)
    link.state_of = lambda: ctrl.state
    try:
        run_realtime(ctrl, link, seconds + 10.0)
    finally:
        link.close()
        printed = line.stop()
    counts = dict(line.counts) if threads else next(json.loads(x)["proxy"] for x in reversed(printed)
                                                    if x.startswith('{"proxy"'))
    s = summary(ctrl)
    ending, reason = outcome(ctrl, s)
    why_unsafe = unsafe(link.sent, link.q_at_send, np.array(go1.per_joint(go1.KP)))
    return {"ending": ending, "reason": reason, "policy_s": s["policy_s"], "distance_m": s["distance_m"],
            "proxy": counts, "bad_crc_dropped": link.bad_packets, "reordered_dropped": ctrl.reordered,
            "max_command_gap_s": s["timing"]["comm"]["max_period_s"],
            "safe_commands": why_unsafe is None, "unsafe": why_unsafe, "commands": len(link.sent)}


def run_rows(bundle: PolicyBundle, names, seconds: float, each=None, repeat: int = 1,
             threads: bool = False) -> dict:
    """Each row of ``names`` ``repeat`` times ({name: [run, ...]}), one simulated robot serving them all, real time:
    ``python -m ftnet.deploy.sim_robot`` (``threads``: the robot and the line threads of this process, which
    :mod:`ftnet.deploy.served` measures against); ``each(name, run)`` hears of each run as it ends."""
    rows: dict[str, list] = {name: [] for name in names}
    robot = SimRobotServer(SimRobot()).start() if threads else Served("ftnet.deploy.sim_robot")
    try:
        for _ in range(repeat):
            for name in names:
                rows[name].append(run_row(bundle, ROWS[name], seconds, robot.port, threads))
                if each:
                    each(name, rows[name][-1])
    finally:
        robot.stop()
    return rows


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", required=True, help="an exported policy folder (deploy.py writes one)")
    p.add_argument("--seconds", type=float, default=4.0)
    p.add_argument("--rows", default=None, help="comma-separated row names (default: all)")
    p.add_argument("--repeat", type=int, default=1, help="run each row this many times (the JSON: each row's first "
                   "run, and how often each ending came)")
    p.add_argument("--threads", action="store_true", help="the simulated robot and the line as threads of this "
                   "process, not processes of their own (only to measure what that costs)")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    bundle = PolicyBundle(a.policy)
    names = a.rows.split(",") if a.rows else list(ROWS)

    def say(name: str, r: dict) -> None:
        print(f"{name}: {r['reason']}; proxy {r['proxy']}, bad CRC {r['bad_crc_dropped']}, overtaken "
              f"{r['reordered_dropped']}, longest gap {r['max_command_gap_s'] * 1e3:.1f} ms, safe {r['safe_commands']}",
              flush=True)
    runs = run_rows(bundle, names, a.seconds, say, a.repeat, a.threads)
    out = {"date": date.today().isoformat(), "card": cli.card_name("cpu"), "command": cli.command_line(
        "python scripts/deploy/impairments.py", argv), "seconds": a.seconds,
        "robot_and_line": "threads of this process" if a.threads else "processes of their own",
        "rows": {name: r[0] for name, r in runs.items()}}
    if a.repeat > 1:
        out["endings"] = {name: {e: sum(x["ending"] == e for x in r) for e in dict.fromkeys(x["ending"] for x in r)}
                          for name, r in runs.items()}
        print("endings:", out["endings"], flush=True)
    cli.write_json(a.json, out)
    return out


if __name__ == "__main__":
    main()
