"""Deploy an FT-Net policy on a Go1 (the paper's Sec. IV, Fig. 2): the policy and E_phi at their own rates, the
robot driven through its low-level interface, a state machine, a safety layer, a log of everything.

    python deploy.py --load_run pretrained/go1_ft_acdr --robot sim --fault FR_calf=0.0@3 --duration 10 --cmd 0.35,0,0
    python -m ftnet.deploy.sim_robot --port 8007 --fault FR_calf=0.0@6          # a simulated robot on its own, then:
    python deploy.py --load_run pretrained/go1_ft_acdr --robot go1 --robot_ip 127.0.0.1 --robot_port 8007
    python deploy.py --load_run RUN --robot go1 --robot_ip ROBOT_IP                  # a real Go1: docs/deploy.md first

``--robot sim`` starts the simulated robot (MuJoCo C, 127.0.0.1; in a process of its own, or with ``--lockstep`` in
this one) and talks to it with this package's codec; ``--robot go1`` goes through Unitree's Go1 SDK binding to the
address you give (no default). Without ``--duration`` (simulated robot only) an operator drives it: keyboard (s Enter: stand up, then start the policy; q
Enter: stop; c Enter, standing: calibrate the feet) or the remote (R1 + R2 + A: stand up, then policy; select or L2 + B: e-stop; the sticks: v_x, v_y, yaw
rate). Ctrl-C damps the motors and ends. The exit status says how it ended (docs/deploy.md, Endings); docs/deploy.md
is the guide.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
sys.path[:0] = [str(ROOT / "src"), str(ROOT)]
os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")

from ftnet import cli  # noqa: E402
from ftnet.deploy.runtime import (BUNDLE_META, EXIT_CODES, Controller, DeployCfg, PolicyBundle,  # noqa: E402
                                  outcome, run_lockstep, run_realtime, status_line, summary)
from ftnet.deploy.safety import SafetyCfg  # noqa: E402


def bundle_for(load_run: str, out: Path, checkpoint: int) -> Path:
    """The exported policy to deploy: ``load_run`` itself if it holds one (adaptor.pt, actor.pt, deploy.json), else
    an export of its checkpoint into ``out/policy`` (on this machine: play.py --export, which needs the training
    stack; on the robot's computer, copy an exported folder instead)."""
    run = Path(load_run)
    if (run / BUNDLE_META).is_file() and any((run / f"adaptor{ext}").is_file() for ext in (".pt", ".onnx")):
        return run
    if not run.is_dir():
        cli.fail_missing_path(load_run) if cli.looks_like_path(load_run) else cli.fail(f"{load_run} is not a directory")
    try:
        import torch  # noqa: F401
    except ImportError:
        cli.fail(f"{load_run} is not an exported policy (deploy.json, adaptor.onnx, actor.onnx), and exporting one "
                 "needs the training stack: export it on a PC (docs/deploy.md, the onboard runtime) and copy the folder")
    task, ckpt = cli.task_and_checkpoint(None, load_run, "logs", checkpoint)
    if task.train.adaptor is None:
        cli.fail(f"{ckpt} is a {task.name} policy, without the adaptor E_phi that deployment needs")
    dest = out / "policy"
    r = subprocess.run([sys.executable, str(ROOT / "play.py"), "--load_run", load_run, "--checkpoint", str(checkpoint),
                        "--export", str(dest), "--steps", "1", "--device", "cpu"], capture_output=True, text=True)
    if r.returncode != 0:
        cli.fail(f"exporting {ckpt} failed:\n{r.stderr[-1500:]}")
    PolicyBundle.write_meta(dest, task)
    estimator = ckpt.parent / "reestablish.pt"  # E_phi^R and the leg readout, for the log (fit_reestablish)
    if estimator.is_file():
        shutil.copy(estimator, dest / "reestablish.pt")
    print(f"[ftnet] exported {ckpt} ({task.name}) to {dest}", flush=True)
    return dest


def operator_key(ctrl: Controller, line: str) -> str:
    """One typed line: ``s`` starts (passive -> stand up; standing -> the policy), ``q`` stops (damping, then the
    end), ``c`` calibrates the feet while standing (:meth:`Controller.calibrate_contacts`, written beside the
    policy); anything else changes nothing. Returns what it did, for the terminal."""
    key = line.strip().lower()
    if key == "s":
        before = ctrl.mode
        ctrl.start("keyboard")
        return f"start: {before} -> {ctrl.mode}" if ctrl.mode != before else f"start: nothing to start in {before}"
    if key == "q":
        ctrl.stop("keyboard")
        return "stop: damping"
    if key == "c":
        if ctrl.mode != "stand":
            return "c calibrates the feet standing: hang the robot passive for 2 s, s Enter, put it down, wait 2 s"
        try:
            cal = ctrl.calibrate_contacts()
        except ValueError as e:
            return f"calibration failed: {e}"
        path = cal.write(ctrl.bundle.path)
        return (f"feet calibrated (offset {', '.join(f'{v:.0f}' for v in cal.offset_raw)}; raw per N "
                f"{', '.join(f'{v:.2f}' for v in cal.raw_per_newton)}; contact above "
                f"{', '.join(f'{v:.0f}' for v in cal.threshold_raw)}), in use now; wrote {path}")
    return f"ignored {line.strip()!r}: s Enter starts, q Enter stops, c Enter calibrates the feet, Ctrl-C damps and ends"


def keyboard_reader():
    """Operator keys from stdin, a line each (:func:`operator_key`), each answered on the terminal."""
    import select

    def poll(ctrl) -> None:
        if not sys.stdin.isatty():
            return
        ready, _, _ = select.select([sys.stdin], [], [], 0)
        if ready:
            print(f"\n[ftnet] {operator_key(ctrl, sys.stdin.readline())}", flush=True)
    return poll


def terminal_status(ctrl: Controller) -> None:
    """The live status line, rewritten in place on a terminal (nothing when stdout is not one)."""
    if sys.stdout.isatty():
        print(f"\r{status_line(ctrl)[:shutil.get_terminal_size().columns - 1]}", end="", flush=True)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--load_run", required=True, help="a run, a committed policy (pretrained/NAME) or an exported "
                   "folder (adaptor.pt, actor.pt, deploy.json)")
    p.add_argument("--checkpoint", type=int, default=-1)
    p.add_argument("--robot", choices=("sim", "go1"), required=True,
                   help="sim: the simulated robot on 127.0.0.1 (python -m ftnet.deploy.sim_robot, started for this run); "
                   "go1: Unitree's SDK to --robot_ip")
    p.add_argument("--robot_ip", default=None, help="--robot go1: the robot's address (no default)")
    p.add_argument("--robot_port", type=int, default=8007, help="--robot go1: the robot's UDP port (Go1: 8007)")
    p.add_argument("--local_port", type=int, default=8080, help="--robot go1: the local UDP port (Go1: 8080)")
    p.add_argument("--model", default="ftnet", help="--robot sim: the simulated robot's physics (ftnet, menagerie)")
    p.add_argument("--robot_fault", action="append", default=[], metavar="SPEC",
                   help="--robot sim: a failure of the simulated robot itself (onset from its first command)")
    p.add_argument("--lockstep", action="store_true",
                   help="--robot sim: the schedule on a virtual clock, one physics step per command")
    p.add_argument("--cmd", default="0,0,0", help="v_x,v_y,yaw rate (m/s, rad/s) once the policy runs (default: "
                   "standing still); from the first time a stick moves, the remote's sticks command instead")
    p.add_argument("--fault", action="append", default=[], metavar="TARGET[:enc]=VALUE[@SECONDS]",
                   help="a motor weakened in software (Kp, Kd, tau scaled by alpha) or an encoder fault on o_t, its "
                        "onset counted from the policy's start (play.py's syntax; the grammar: python play.py --help)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="--robot sim: no operator: start, stand up, run the policy S seconds, end in damping")
    p.add_argument("--comm_hz", type=float, default=None, help="the robot's rate (default 500; lockstep: the physics')")
    p.add_argument("--adaptor_hz", type=float, default=50.0, help="E_phi's rate (default 50, the policy's)")
    p.add_argument("--foot_raw_per_newton", type=float, default=None,
                   help="the foot sensors' raw units per newton (default: the simulated robot's; calibrate a Go1)")
    p.add_argument("--dry_run", action="store_true",
                   help="the robot hung up: everything runs on its real state, but the motors get zero gains; the "
                        "would-be targets are logged and plotted (targets.png)")
    p.add_argument("--rt_priority", type=int, default=None, metavar="N",
                   help="the communication thread under SCHED_FIFO at priority N and the memory locked, where the OS "
                        "allows (default: off; on loopback it stalled the policy and adaptor threads up to 0.35 s, "
                        "docs/deploy.md); summary.json says what was granted")
    p.add_argument("--torque_fraction", type=float, default=1.0,
                   help="keep each motor's PD torque within this share of its effort limit (1.0: the training env's "
                        "clip; lower for a softer first stand)")
    p.add_argument("--max_s", type=float, default=None, help="end the run after this long: a walking robot stands, "
                   "then damps (default: 600 s for --robot sim, never for --robot go1)")
    p.add_argument("--backend", choices=("auto", "torchscript", "onnx"), default="auto",
                   help="how the networks run: TorchScript (needs torch) or ONNX (needs onnxruntime: the robot's "
                        "onboard runtime); default: TorchScript where torch is installed")
    p.add_argument("--log", default="out/deploy", help="where the log, summary.json and the plots go")
    p.add_argument("--no_plot", action="store_true", help="no velocity and gait plots (play.py's figures)")
    args = p.parse_args(argv)

    from ftnet.deploy.runtime import FOOT_RAW_PER_NEWTON
    from ftnet.envs.fault_specs import parse_faults

    try:
        faults = parse_faults(args.fault)
        robot_faults = parse_faults(args.robot_fault)
    except ValueError as e:
        cli.fail(f"--fault: {e}")
    if args.robot == "go1" and not args.robot_ip:
        cli.fail("--robot go1 needs --robot_ip: the robot's address is yours to give (there is no default)")
    if args.robot == "go1" and (args.lockstep or args.robot_fault):
        cli.fail("--lockstep and --robot_fault are for --robot sim")
    if args.robot == "go1" and args.duration is not None:
        cli.fail("--duration is for --robot sim: a real robot starts only when its operator says so (s Enter, or "
                 "R1 + R2 + A on the remote)")
    if not 0.0 < args.torque_fraction <= 1.0:
        cli.fail(f"--torque_fraction must be in (0, 1], got {args.torque_fraction}")
    if args.duration is None and args.lockstep:
        cli.fail("--lockstep runs without an operator: give --duration")
    out = Path(args.log)
    out.mkdir(parents=True, exist_ok=True)
    try:
        bundle = PolicyBundle(bundle_for(args.load_run, out, args.checkpoint), args.backend)
    except (FileNotFoundError, ImportError) as e:
        cli.fail(str(e))
    meta = bundle.meta
    foot = args.foot_raw_per_newton or FOOT_RAW_PER_NEWTON
    cmd = cli.parse_cmd(args.cmd)

    server = robot = None
    if args.robot == "sim" and args.lockstep:  # a virtual clock: this process steps it
        from ftnet.deploy.sim_robot import SimRobot, SimRobotServer
        from ftnet.deploy.transport import UdpLink

        robot = SimRobot(args.model, robot_faults, foot_raw_per_newton=foot)
        server = SimRobotServer(robot, 0, "127.0.0.1", lockstep=True).start()
        link = UdpLink("127.0.0.1", server.port)
        where = f"simulated Go1 ({args.model}) on 127.0.0.1:{server.port}"
    elif args.robot == "sim":  # the wall clock: the robot a process of its own, as a robot is (ftnet.deploy.served)
        from ftnet.deploy.served import Served
        from ftnet.deploy.transport import UdpLink

        try:
            server = Served("ftnet.deploy.sim_robot", "--model", args.model, "--foot_raw_per_newton", str(foot),
                            *[f"--fault={f}" for f in args.robot_fault])
        except RuntimeError as e:
            cli.fail(str(e))
        link = UdpLink("127.0.0.1", server.port)
        where = f"simulated Go1 ({args.model}, a process of its own) on 127.0.0.1:{server.port}"
    else:
        from ftnet.deploy.transport import SdkLink

        try:
            link = SdkLink(args.robot_ip, args.robot_port, args.local_port)
        except (ImportError, ValueError) as e:
            cli.fail(str(e))
        where = f"Go1 at {args.robot_ip}:{args.robot_port} (Unitree SDK)"
    max_s = args.max_s if args.max_s is not None else (600.0 if args.robot == "sim" else None)
    comm_hz = args.comm_hz or (1.0 / robot.dt if args.lockstep else 500.0)
    from ftnet.deploy.contacts import FootCalibration

    contacts = None if args.foot_raw_per_newton else FootCalibration.read(bundle.path)
    if contacts is not None:
        print(f"[ftnet] the feet as calibrated in {bundle.path / 'contacts.json'}", flush=True)
    cfg = DeployCfg(comm_hz=comm_hz, adaptor_hz=args.adaptor_hz, foot_raw_per_newton=foot, dry_run=args.dry_run,
                    contacts=contacts,
                    safety=SafetyCfg(max_tilt=float(meta.get("max_tilt", 1.2)), torque_fraction=args.torque_fraction))
    try:
        ctrl = Controller(bundle, cfg, cmd, faults, duration=args.duration, use_remote=True)
    except ValueError as e:
        cli.fail(f"--fault: {e}")
    print(f"[ftnet] deploying {bundle.path} ({meta['task']}, {bundle.backend}) on the {where}: "
          f"{'lockstep' if args.lockstep else 'real time'}, comm {comm_hz:g} Hz, policy {cfg.policy_hz:g} Hz, adaptor "
          f"{cfg.adaptor_hz:g} Hz" + (f", {args.duration:g} s of policy" if args.duration else
                                      "; s Enter (or R1 + R2 + A on the remote): stand up, again: start the policy; "
                                      "q Enter (L2 + B, select): stop; Ctrl-C: damp and end"), flush=True)
    t0 = time.monotonic()
    try:
        if args.lockstep:
            run_lockstep(ctrl, link, comm_hz, max_s)
        else:
            run_realtime(ctrl, link, max_s, keyboard=None if args.duration else keyboard_reader(),
                         status=terminal_status, log_file=out / "log.jsonl",
                         rt_priority=args.rt_priority)
    finally:
        link.close()
        if server is not None:
            server.stop()
    result = summary(ctrl)
    result.update(load_run=args.load_run, robot=args.robot, model=args.model if args.robot == "sim" else None,
                  lockstep=args.lockstep, cmd=list(cmd), wall_s=time.monotonic() - t0,
                  robot_faults=args.robot_fault, fault=args.fault, adaptor_hz=cfg.adaptor_hz,
                  bad_packets=link.bad_packets)
    ending, reason = outcome(ctrl, result)
    if ending == "no state":
        reason = f"no state from {where} in {3.0:g} s: is it on, in low-level mode, and is this the right address?"
    result.update(ending=ending, reason=reason, exit_code=EXIT_CODES[ending])
    write_log(out, ctrl, result, plot=not args.no_plot)
    print(f"\n[ftnet] {reason}", flush=True)
    print(f"[ftnet] {ending}: {result['policy_s']:.1f} s of policy, "
          f"{result['distance_m']:.2f} m (leg odometry), states {' > '.join(result['states'])}, rates comm "
          f"{_hz(result['rate_hz']['comm'])} policy {_hz(result['rate_hz']['policy'])} adaptor "
          f"{_hz(result['rate_hz']['adaptor'])} Hz, {len(result['safety_events'])} safety event(s); wrote "
          f"{out / 'summary.json'}, {out / 'log.json'}", flush=True)
    return result


def _hz(v) -> str:
    return "-" if v is None else f"{v:.1f}"


def add_readouts(ctrl: Controller) -> str:
    """What the adaptor believes, into every record: E_phi^R's alpha estimate (mean, standard deviation) and the
    leg readout, from the logged e_phi (``reestablish.pt`` in the policy's folder, ``python -m
    ftnet.evaluation.fit_reestablish``). Computed after the run, on a machine with the evaluation stack; returns
    what happened."""
    path = ctrl.bundle.path / "reestablish.pt"
    if not path.is_file() or not ctrl.records:
        return "no reestablish.pt beside the policy"
    try:
        import torch

        from ftnet.viewer.session import LEG_CLASSES, load_estimators
    except ImportError as e:
        return f"not computed here ({e})"
    net, legs = load_estimators(path, "cpu")
    e = torch.tensor([r["e_phi"] for r in ctrl.records])
    with torch.inference_mode():
        mean, std = net(e)
        probs = legs(e) if legs is not None else None
    for k, r in enumerate(ctrl.records):
        r["alpha_estimate"], r["alpha_estimate_std"] = mean[k, :12].tolist(), std[k, :12].tolist()
        if probs is not None:
            r["leg_readout"] = {"leg": LEG_CLASSES[int(probs[k].argmax())], "p": float(probs[k].max())}
    return "added"


def write_log(out: Path, ctrl: Controller, result: dict, plot: bool = True) -> None:
    """summary.json, log.json (every policy step's record and the events) and the velocity and gait plots."""
    result["readouts"] = add_readouts(ctrl)
    (out / "summary.json").write_text(json.dumps(result, indent=1))
    (out / "log.json").write_text(json.dumps({"records": ctrl.records, "events": ctrl.events,
                                              "periods": {k: v.periods for k, v in ctrl.timing.items()}}))
    if plot and ctrl.records:
        try:
            from ftnet.evaluation.plots import gait_plot, velocity_plot
        except ImportError:
            return
        velocity_plot(ctrl.records, out / "velocity.png", "deploy: commanded and leg-odometry v_x")
        gait_plot(ctrl.records, out / "gait.png", "deploy: foot contacts")
        if ctrl.cfg.dry_run:
            targets_plot(ctrl.records, out / "targets.png")


def targets_plot(records: list[dict], path: Path) -> None:
    """A dry run's would-be joint targets against the measured angles, one panel per joint."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ftnet import go1

    t = [r["t"] for r in records]
    fig, axes = plt.subplots(4, 3, figsize=(12, 9), sharex=True)
    for j, ax in enumerate(axes.flat):
        ax.plot(t, [r["targets"][j] for r in records], label="target (not sent)")
        ax.plot(t, [r["q"][j] for r in records], label="measured")
        ax.set_title(go1.JOINT_NAMES[j], fontsize=9)
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("policy time [s]")
    fig.suptitle("dry run: the policy's joint targets [rad], with zero gains sent")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main()["exit_code"])
