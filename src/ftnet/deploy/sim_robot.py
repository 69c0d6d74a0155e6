"""A simulated Go1 that speaks the Go1's own low-level protocol on 127.0.0.1, so that a deployment (this package's,
or any Go1 low-level client, Unitree's SDK included) is rehearsed before it meets the robot.

    python -m ftnet.deploy.sim_robot --port 8007 [--model ftnet|menagerie] [--fault FR_calf=0.0@6] [--lockstep]

The robot is the MuJoCo C Go1 of sim-to-sim (``ftnet.envs.scene.build_scene``, flat ground), its 12 actuators
driven as Unitree's motor driver drives them: each physics step, per motor in servo mode (0x0A),

    tau = tau_ff + Kp (q_des - q) + Kd (dq_des - dq),   saturated at the motor's effort limit,

from the latest LowCmd, and no torque in any other mode. With Kp 30 / 50 / 50 and Kd 2 this is the training model's
own position actuators, term for term (the same doubles), so a deployment replays sim-to-sim exactly.

It answers every LowCmd with a LowState: IMU (quaternion, gyroscope, accelerometer from the trunk's velocity change,
rpy), joints (q, dq, tauEst), foot forces in the sensors' raw units (the touch sensors' newtons times
``foot_raw_per_newton``, rounded up: a raw reading above threshold x scale is then exactly a force above the
threshold, as the env decides contact), a tick (ms of simulated time) and the wireless-remote bytes (``press``).
Real time (default): the physics runs on its own clock and each command is answered at once with the newest state.
``--lockstep``: each command advances the physics by exactly one step before it is answered (a virtual clock: a
client's schedule then fixes the whole run).

``--fault``: a failure of the robot itself, whatever it is sent (the kinds of ``play.py --fault``, the onset
counted from the first command received): a weak or dead motor (Eq. 7: its gain, damping and effort limit scaled
by alpha; Eq. 9's calf constraint below s_thres), a locked joint, an intermittent motor, a stuck, biased or noisy
encoder (what the robot reports).
"""

from __future__ import annotations

import argparse
import math
import socket
import threading
import time

import mujoco
import numpy as np
import torch

from ftnet.config import FaultCfg, TerrainCfg
from ftnet.deploy.codec import (BadPacket, LowCmd, LowState, MODE_SERVO, Remote, decode_low_cmd, encode_low_state,
                                encode_remote, LOW_CMD_SIZE)
from ftnet.deploy.runtime import FOOT_RAW_PER_NEWTON, collector_off
from ftnet.deploy.served import until_stopped
from ftnet import go1
from ftnet.envs.faults import FAULT_SYNTAX, FaultSpec, FaultState, MjJointLimits, parse_faults
from ftnet.envs.scene import MODEL_VARIANTS, build_scene
from ftnet.envs.terrain import Terrain



def _quat_to_rpy(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


class SimRobot:
    """One simulated Go1 (MuJoCo C). ``command(cmd)`` sets the motors' command, ``step()`` one physics step,
    ``state()`` the LowState it reports. ``faults``: robot-side failures (their onsets from the first command)."""

    def __init__(self, model: str = "ftnet", faults: list[FaultSpec] | None = None, seed: int = 0,
                 foot_raw_per_newton: float = FOOT_RAW_PER_NEWTON, fault_cfg: FaultCfg = FaultCfg(),
                 foot_offset_raw=(0.0, 0.0, 0.0, 0.0), foot_drift_raw_per_s=(0.0, 0.0, 0.0, 0.0)) -> None:
        self.model = build_scene(Terrain(TerrainCfg(kind="flat")), variant=model)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.dt = float(m.opt.timestep)
        self._act = [m.actuator(name).id for name in go1.JOINT_NAMES]
        self._limit = m.actuator_forcerange[self._act, 1].copy()  # the effort limits, N m
        # the motor driver's law as general actuators: force = ctrl - Kp q - Kd dq, ctrl = tau_ff + Kp q_des + Kd dq_des
        m.actuator_gaintype[self._act] = mujoco.mjtGain.mjGAIN_FIXED
        m.actuator_biastype[self._act] = mujoco.mjtBias.mjBIAS_AFFINE
        m.actuator_gainprm[self._act, :] = 0.0
        m.actuator_gainprm[self._act, 0] = 1.0
        m.actuator_biasprm[self._act, :] = 0.0
        m.actuator_ctrllimited[self._act] = 0
        self._limits = MjJointLimits(m)
        self.fault_cfg = fault_cfg
        self.faults = FaultState(1, "cpu", self.dt)
        self.faults.set_scripted(list(faults or []))
        self.generator = torch.Generator().manual_seed(seed)
        self._default = torch.tensor(go1.DEFAULT_JOINT_POS)
        adr = {m.sensor(i).name: int(m.sensor_adr[i]) for i in range(m.nsensor)}
        self._foot_adr = [adr[s] for s in go1.FOOT_TOUCH_SENSORS]
        self.foot_raw_per_newton = np.broadcast_to(np.asarray(foot_raw_per_newton, dtype=np.float64), (4,)).copy()
        """Each foot's scale, raw units per newton (one number: the same for all four)."""
        self.foot_offset_raw = np.asarray(foot_offset_raw, dtype=np.float64)
        """Each foot's reading with no load, as a real Go1's sensors have (ftnet.deploy.contacts calibrates it)."""
        self.foot_drift_raw_per_s = np.asarray(foot_drift_raw_per_s, dtype=np.float64)
        """How fast each offset drifts (raw units per second of simulated time)."""
        self.fault_events: list[dict] = []
        """Each change of the set of weakened motors: simulated time, which, and their alpha."""
        self.on_fault = None
        """Called with each of those events as it happens (``python -m ftnet.deploy.sim_robot`` prints them)."""
        self._weak: frozenset = frozenset()
        self.hung = False
        """Hung up on a stand: the trunk held 0.6 m above the ground, the feet in the air."""
        self.cmd = LowCmd()
        self.commands = 0
        """LowCmds received; the faults' clock starts at the first."""
        self.fault_steps = 0
        self.remote = Remote()
        self.reset()

    def reset(self, qpos: np.ndarray | None = None, qvel: np.ndarray | None = None) -> None:
        """The robot at the ``home`` keyframe (standing pose, 0.34 m up), or at the given state."""
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
        if qpos is not None:
            d.qpos[:] = qpos
        if qvel is not None:
            d.qvel[:] = qvel
        mujoco.mj_forward(m, d)
        self._last_vel = d.qvel[0:3].copy()
        self._acc = np.array([0.0, 0.0, 9.81])
        self.faults.restart(torch.ones(1, dtype=torch.bool))
        self.fault_steps = 0
        self._weak = frozenset()

    def command(self, cmd: LowCmd) -> None:
        self.cmd = cmd
        self.commands += 1

    def new_session(self) -> None:
        """A new client: the robot back at its rest pose, the motors off until it commands them, the faults' clock
        waiting for its first command, as a robot switched on again would be."""
        self.reset()
        self.cmd = LowCmd()
        self.commands = 0

    def press(self, remote: Remote) -> None:
        """What the wireless remote reports from now on (buttons held, sticks)."""
        self.remote = remote

    def _apply_faults(self) -> np.ndarray:
        """Robot-side failures in force now into the C model (as sim-to-sim writes them: Eq. 7 into gain, damping
        and effort limit, Eq. 9 and locks into the joint ranges); the strengths (12,)."""
        f = self.faults
        q = torch.as_tensor(self.data.qpos[7:19], dtype=torch.float32).unsqueeze(0)
        f.update(torch.tensor([self.fault_steps]), q, self.generator)
        strength = f.strength[0].double().numpy()
        self._limits.write(f, self.fault_cfg)
        weak = frozenset(go1.JOINT_NAMES[j] for j in np.flatnonzero(strength < 1.0))
        if weak != self._weak:  # a failure fired (or ended): into the log, and to whoever listens
            event = {"t": float(self.data.time), "weak_motors": sorted(weak),
                     "alpha": {go1.JOINT_NAMES[j]: round(float(strength[j]), 3) for j in np.flatnonzero(strength < 1.0)}}
            self.fault_events.append(event)
            if self.on_fault is not None:
                self.on_fault(event)
            self._weak = weak
        return strength

    def step(self) -> None:
        """One physics step under the latest command (and, once a command came, the robot's own failures)."""
        m, d, c = self.model, self.data, self.cmd
        strength = self._apply_faults() if self.commands else np.ones(12)
        servo = (c.mode == MODE_SERVO).astype(np.float64)
        kp, kd = servo * c.kp, servo * c.kd
        ctrl = servo * c.tau + kp * c.q + kd * c.dq
        m.actuator_gainprm[self._act, 0] = strength
        m.actuator_biasprm[self._act, 1] = -strength * kp
        m.actuator_biasprm[self._act, 2] = -strength * kd
        m.actuator_forcerange[self._act, 0] = -strength * self._limit
        m.actuator_forcerange[self._act, 1] = strength * self._limit
        d.ctrl[self._act] = ctrl
        if self.hung:
            d.qpos[0:3], d.qpos[3:7], d.qvel[0:6] = (0.0, 0.0, 0.6), (1.0, 0.0, 0.0, 0.0), 0.0
        mujoco.mj_step(m, d)
        if self.commands:
            self.fault_steps += 1
        vel = d.qvel[0:3].copy()
        acc_world = (vel - self._last_vel) / self.dt + np.array([0.0, 0.0, 9.81])
        self._last_vel = vel
        rot = d.xmat[1].reshape(3, 3)  # the trunk's orientation (body 1)
        self._acc = rot.T @ acc_world

    def state(self) -> LowState:
        d = self.data
        q, dq = d.qpos[7:19].copy(), d.qvel[6:18].copy()
        if self.faults.encoder_faults and self.commands:  # what faulty encoders report
            o = torch.zeros(1, 49)
            o[0, 9:21] = torch.as_tensor(q - go1.DEFAULT_JOINT_POS, dtype=torch.float32)
            o[0, 21:33] = torch.as_tensor(dq, dtype=torch.float32)
            o = self.faults.corrupt(o, torch.tensor([self.fault_steps]), torch.as_tensor(q, dtype=torch.float32)[None],
                                    self._default, 1.0, self.generator)
            q = (o[0, 9:21].double().numpy() + np.asarray(go1.DEFAULT_JOINT_POS))
            dq = o[0, 21:33].double().numpy()
        quat = d.qpos[3:7].copy()
        return LowState(quaternion=quat, gyroscope=d.qvel[3:6].copy(), accelerometer=self._acc.copy(),
                        rpy=_quat_to_rpy(quat), mode=self.cmd.mode.copy(), q=q, dq=dq,
                        tau_est=d.actuator_force[self._act].copy(),
                        foot_force=np.ceil(d.sensordata[self._foot_adr] * self.foot_raw_per_newton
                                           + self.foot_offset_raw + self.foot_drift_raw_per_s * d.time),
                        tick=int(round(d.time * 1000.0)), remote=encode_remote(self.remote))


class SimRobotServer:
    """:class:`SimRobot` behind the Go1's UDP protocol on ``host:port`` (only 127.0.0.1 by default): every valid
    LowCmd is answered with a LowState to its sender. Real time: a thread steps the physics on the wall clock;
    lockstep: each command steps it once, then the answer goes.

    A new client (another address, or, in real time, the first command after ``session_gap_s`` of silence, as when
    deploy.py is run again from the same port) gets a fresh robot (:meth:`SimRobot.new_session`); in real time the
    first client does too, so that no client's first state finds the robot landing from the server's start (an
    automatic stand-up begun there once commanded a thigh past its stop, and another run's first stand-up was damped,
    its rule not recorded); ``events`` logs each client and each reset, and ``on_event`` (if given) hears of them as
    they happen."""

    def __init__(self, robot: SimRobot, port: int = 0, host: str = "127.0.0.1", lockstep: bool = False,
                 session_gap_s: float = 2.0, on_event=None) -> None:
        self.robot, self.lockstep = robot, lockstep
        self.session_gap_s, self.on_event = session_gap_s, on_event
        self.events: list[dict] = []
        self._client, self._last_cmd = None, None
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, int(port)))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.host = host
        self.bad_packets = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

    def start(self) -> "SimRobotServer":
        self._threads = [threading.Thread(target=self._serve, daemon=True)]
        if not self.lockstep:
            self._threads.append(threading.Thread(target=self._physics, daemon=True))
        for t in self._threads:
            t.start()
        return self

    def _physics(self) -> None:
        dt, next_t = self.robot.dt, time.monotonic()
        while not self._stop.is_set():
            with self._lock:
                self.robot.step()
            next_t += dt
            delay = next_t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -0.1:  # fell behind by more than 0.1 s (a slow machine): do not try to catch up
                next_t = time.monotonic()

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(2 * LOW_CMD_SIZE)
            except (TimeoutError, socket.timeout):
                continue
            except OSError:
                return
            try:
                cmd = decode_low_cmd(data)
            except BadPacket:
                self.bad_packets += 1
                continue
            now = time.monotonic()
            if self._client is None:  # real time, the robot has dropped and landed since the server started: a
                fresh = not self.lockstep  # first client's stand-up starts from the rest pose, as every later one's
            else:
                fresh = addr != self._client or (not self.lockstep and now - self._last_cmd > self.session_gap_s)
            if self._client is None or fresh:
                self._event({"t": now, "client": f"{addr[0]}:{addr[1]}", "robot_reset": fresh})
            self._client, self._last_cmd = addr, now
            with self._lock:
                if fresh:
                    self.robot.new_session()
                self.robot.command(cmd)
                if self.lockstep:
                    self.robot.step()
                reply = encode_low_state(self.robot.state())
            try:
                self.sock.sendto(reply, addr)
            except OSError:
                pass

    def _event(self, event: dict) -> None:
        self.events.append(event)
        if self.on_event is not None:
            self.on_event(event)

    def stop(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=1.0)
        self.sock.close()


def main(argv: list[str] | None = None) -> None:
    from ftnet import cli

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--port", type=int, default=8007, help="UDP port to listen on (default 8007, the Go1's)")
    p.add_argument("--host", default="127.0.0.1", help="interface to listen on (default 127.0.0.1, this machine)")
    p.add_argument("--model", default="ftnet", choices=tuple(MODEL_VARIANTS), help="the robot's physics: "
                   + "; ".join(f"{k}: {v}" for k, v in MODEL_VARIANTS.items()))
    p.add_argument("--fault", action="append", default=[], metavar="TARGET[:enc]=VALUE[@SECONDS]",
                   help=f"a failure of the robot itself, its onset from the first command received: {FAULT_SYNTAX}")
    p.add_argument("--lockstep", action="store_true", help="one physics step per command received (no wall clock)")
    p.add_argument("--foot_raw_per_newton", type=float, nargs="+", default=[FOOT_RAW_PER_NEWTON],
                   help="the foot sensors' scale: one number, or four (FR FL RR RL), raw units per newton")
    p.add_argument("--foot_offset_raw", type=float, nargs=4, default=[0.0] * 4, metavar=("FR", "FL", "RR", "RL"),
                   help="each foot sensor's reading with no load (a real Go1's are not 0: rehearse calibration)")
    p.add_argument("--foot_drift_raw_per_s", type=float, nargs=4, default=[0.0] * 4, metavar=("FR", "FL", "RR", "RL"),
                   help="how fast each offset drifts (raw units per second)")
    p.add_argument("--seconds", type=float, default=None, help="stop after this many seconds (default: Ctrl-C)")
    args = p.parse_args(argv)
    try:
        faults = parse_faults(args.fault)
    except ValueError as e:
        cli.fail(f"--fault: {e}")
    scale = args.foot_raw_per_newton
    if len(scale) not in (1, 4):
        cli.fail("--foot_raw_per_newton takes one number or four")
    robot = SimRobot(args.model, faults, foot_raw_per_newton=scale if len(scale) == 4 else scale[0],
                     foot_offset_raw=args.foot_offset_raw, foot_drift_raw_per_s=args.foot_drift_raw_per_s)

    def say(e: dict) -> None:
        print(f"[ftnet] client {e['client']}" + (": a new session, the robot reset to its rest pose" if
                                                 e["robot_reset"] else ": connected"), flush=True)
    robot.on_fault = lambda e: print(f"[ftnet] at {e['t']:.2f} s: " + (", ".join(f"{k} alpha {v:g}" for k, v in
                                     e["alpha"].items()) or "every motor healthy again"), flush=True)
    try:
        server = SimRobotServer(robot, args.port, args.host, args.lockstep, on_event=say).start()
    except OSError as e:
        cli.fail(f"cannot listen on {args.host}:{args.port}: {e.strerror or e} (another simulated robot? --port)")
    print(f"[ftnet] simulated Go1 ({args.model}, {'lockstep' if args.lockstep else 'real time'}, dt "
          f"{robot.dt:g} s) listening on {server.host}:{server.port}; faults: "
          f"{', '.join(args.fault) or 'none'}", flush=True)
    try:
        with collector_off():
            until_stopped(args.seconds)
    finally:
        server.stop()


if __name__ == "__main__":
    main()
