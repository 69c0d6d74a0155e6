"""The deployment runtime: an exported FT-Net policy and its adaptor E_phi driving a Go1 through its low-level
interface, at their own rates, as the paper deploys it (Sec. IV, Fig. 2).

Three activities share one :class:`Controller`:

* communication at the robot's rate (``comm_hz``, 500 Hz on a Go1): take the newest LowState, run the safety
  checks, send the current command (every cycle, whatever the other two are doing);
* the policy at 50 Hz: o_t from the newest state (the env's own definition, :func:`ftnet.envs.layout.
  compose_policy_obs`), pi(o_t, e) with the newest latent e, new joint targets;
* the adaptor at ``adaptor_hz``: e = E_phi(o_{t-1} ... o_{t-30}) from the newest history, swapped in whole.

:func:`run_realtime` runs them as three threads on the wall clock, each logging its measured period and jitter;
:func:`run_lockstep` runs the same schedule on a virtual clock in one thread (against a lockstep simulated robot it
reproduces ``ftnet.evaluation.sim2sim`` step for step).

The state machine: ``passive`` (zero torque) until state arrives and the operator starts; ``standup``: the targets
move smoothly from where the joints are to the default pose (``standup_s``), then ``stand`` holds it; ``policy``;
``damping`` (Kp 0, Kd ``damping_kd``) on stop, an e-stop, SIGINT or any safety rule (:mod:`ftnet.deploy.safety`),
and at the end. ``duration``: no operator, it starts by itself, stands up, runs the policy that long, then damps.

Faults on hardware (``faults``): a healthy robot's motor weakened in software, at the command level: its Kp, Kd
and tau scaled by alpha (the PD torque then stays within alpha times the limit, since the targets keep the PD
torque within the limit); encoder faults applied to o_t. Their onsets count from the policy's start.

The runtime computes in numpy (float32, the env's arithmetic) and runs the two networks through a backend: the
TorchScript models (adaptor.pt, actor.pt) where torch is installed, else the ONNX models (adaptor.onnx,
actor.onnx) through onnxruntime. It needs numpy alone besides (never torch, the configs, warp, mujoco_warp or
rsl-rl) and imports on Python 3.8: it runs on the robot's own computer (docs/deploy.md, the onboard runtime).
"""

from __future__ import annotations

import collections
import contextlib
import gc
import json
import math
import os
import platform
import queue
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from types import SimpleNamespace

import numpy as np

from ftnet.deploy.codec import MODE_SERVO, LowCmd, LowState, decode_remote
from ftnet.deploy.contacts import FootCalibration, fit
from ftnet.deploy.estimate import LegOdometry, trunk_height
from ftnet.deploy.safety import EFFORT, SafetyCfg, check_state, clamp_targets, tilt
from ftnet import go1
from ftnet.envs.fault_specs import FaultSpec
from ftnet.envs.layout import compose_policy_obs
from ftnet.envs.math import quat_rotate_inverse

FOOT_RAW_PER_NEWTON = 10.0
"""The simulated robot's foot-force scale, raw units per newton (a standing Go1's 31 N a foot reads 312). A real
Go1's sensors have their own: calibrate (docs/deploy.md) and pass it to deploy.py (``--foot_raw_per_newton``)."""
START_CHORD = frozenset({"R1", "R2", "A"})
"""The remote's start: R1, R2 and A held together, a chord that Unitree's sport mode does not use (its documented
ones are L2 + A, L2 + B, start, select, and R1 or R2 alone), so that a habit from sport mode never starts a
policy."""
BUNDLE_META = "deploy.json"
"""The file beside adaptor.pt and actor.pt that says how the policy sees the robot (written by deploy.py)."""
BACKENDS = ("torchscript", "onnx")
"""How the two networks run: TorchScript (adaptor.pt, actor.pt; needs torch) or ONNX (adaptor.onnx, actor.onnx;
needs onnxruntime)."""


@dataclass(frozen=True)
class DeployCfg:
    comm_hz: float = 500.0
    """The robot's rate: state in, command out (a Go1: 500 Hz)."""
    policy_hz: float = 50.0
    """The policy's rate (the training env's 50 Hz)."""
    adaptor_hz: float = 50.0
    """E_phi's rate; the paper runs it in a thread of its own, it may be lower than the policy's."""
    standup_s: float = 2.0
    """Time to move the joints from where they are to the default pose."""
    hold_s: float = 0.5
    """``duration`` runs: the standing pose held this long before the policy starts."""
    damping_kd: float = 5.0
    """Kd of the damping state (Kp 0): the robot sinks slowly instead of falling."""
    foot_raw_per_newton: float = FOOT_RAW_PER_NEWTON
    """The foot sensors' raw units per newton: the simulated robot's (:data:`FOOT_RAW_PER_NEWTON`); calibrate a real
    Go1's (docs/deploy.md)."""
    contacts: FootCalibration | None = None
    """The feet's calibration (:mod:`ftnet.deploy.contacts`, ``contacts.json`` beside the policy); None: no offset and
    ``foot_raw_per_newton`` for every foot."""
    stance_newton: float = 20.0
    """Leg odometry counts a foot as planted above this load (N): a foot that touches lightly may still slide."""
    max_cmd: tuple[float, float, float] = (1.0, 0.5, 1.0)
    """The remote's sticks at full deflection command these v_x, v_y (m/s) and yaw rate (rad/s)."""
    dry_run: bool = False
    """The robot hung up: the state machine and the policy run on the robot's real state, but every command goes
    out with zero gains and zero torque (the motors stay limp); damping stays damping. What would have been sent is in
    ``log.json`` (``targets``) and ``targets.png``."""
    stick_deadband: float = 0.05
    """A stick within this of its centre reads 0 (its rest position is never exactly 0)."""
    safety: SafetyCfg = field(default_factory=SafetyCfg)


def _torch():
    """torch, or None where it is not installed (the robot's onboard runtime)."""
    try:
        import torch
    except ImportError:
        return None
    return torch


class _TorchScriptModel:
    """A TorchScript module called on numpy float32 arrays (one thread's worth of torch)."""

    def __init__(self, file: Path) -> None:
        self.torch = _torch()
        self.module = self.torch.jit.load(str(file)).eval()

    def __call__(self, *xs: np.ndarray) -> np.ndarray:
        with self.torch.inference_mode():
            return self.module(*(self.torch.from_numpy(x) for x in xs)).numpy()


class _OnnxModel:
    """An ONNX model under onnxruntime, on one thread (its inputs by position)."""

    def __init__(self, file: Path) -> None:
        import onnxruntime as ort

        opts = ort.SessionOptions()
        opts.intra_op_num_threads, opts.inter_op_num_threads = 1, 1
        self.session = ort.InferenceSession(str(file), opts, providers=["CPUExecutionProvider"])
        self.names = [i.name for i in self.session.get_inputs()]

    def __call__(self, *xs: np.ndarray) -> np.ndarray:
        return self.session.run(None, dict(zip(self.names, xs)))[0]


class PolicyBundle:
    """An exported policy: E_phi (history (1, N, 49) -> e) and pi ((o_t, e) -> a), each as TorchScript (adaptor.pt,
    actor.pt) and ONNX (adaptor.onnx, actor.onnx), and deploy.json (the task's observation settings, action scale,
    default pose, gains). ``backend``: one of :data:`BACKENDS`, or "auto": TorchScript where torch is installed
    (bit for bit the training stack's numbers), else ONNX. Both models take and return numpy float32 arrays."""

    def __init__(self, path: str | Path, backend: str = "auto") -> None:
        path = Path(path)
        if backend == "auto":
            backend = "torchscript" if _torch() is not None and (path / "actor.pt").is_file() else "onnx"
        if backend not in BACKENDS:
            raise ValueError(f"backend must be auto or one of {', '.join(BACKENDS)}, got {backend!r}")
        ext, model = {"torchscript": (".pt", _TorchScriptModel), "onnx": (".onnx", _OnnxModel)}[backend]
        missing = [f for f in ("adaptor" + ext, "actor" + ext, BUNDLE_META) if not (path / f).is_file()]
        if missing:
            raise FileNotFoundError(f"{path} lacks {', '.join(missing)} (deploy.py --load_run RUN writes them)")
        self.path, self.backend = path, backend
        self.adaptor = model(path / ("adaptor" + ext))
        self.actor = model(path / ("actor" + ext))
        self.meta = json.loads((path / BUNDLE_META).read_text())
        self.obs_cfg = SimpleNamespace(**self.meta["observations"])  # ObservationsCfg's fields, as the task set them
        self.action_scale = float(self.meta["action_scale"])
        self.clip_actions = float(self.meta["clip_actions"])
        self.history_length = int(self.meta["history_length"])
        self.default = np.asarray(self.meta["default_joint_pos"], dtype=np.float64)
        self.kp = np.asarray(self.meta["kp"], dtype=np.float64)
        self.kd = np.asarray(self.meta["kd"], dtype=np.float64)
        self.default32 = self.default.astype(np.float32)
        oc = self.obs_cfg
        self._cmd_scale = np.array([oc.lin_vel_scale, oc.lin_vel_scale, oc.ang_vel_scale], dtype=np.float32)
        self._gravity = np.array([[0.0, 0.0, -1.0]], dtype=np.float32)
        self.warm_up()

    def warm_up(self, calls: int = 3) -> None:
        """Run both models a few times on zeros: a model's first calls optimise or allocate (tens of ms), which must
        not happen inside the 500 Hz loop."""
        for _ in range(calls):
            e = self.adaptor(np.zeros((1, self.history_length, 49), dtype=np.float32))
            self.actor(np.zeros((1, 49), dtype=np.float32), e)

    @staticmethod
    def write_meta(path: str | Path, task) -> Path:
        """deploy.json for ``task`` (a TaskCfg) beside an export."""
        env = task.env
        meta = {"task": task.name, "observations": asdict(env.observations), "action_scale": env.action_scale,
                "clip_actions": env.clip_actions, "history_length": env.observations.history_length or 30,
                "default_joint_pos": list(go1.DEFAULT_JOINT_POS), "kp": list(go1.per_joint(go1.KP)),
                "kd": [go1.KD] * go1.NUM_JOINTS, "policy_dt": env.policy_dt, "max_tilt": env.termination.max_tilt}
        out = Path(path) / BUNDLE_META
        out.write_text(json.dumps(meta, indent=1))
        return out

    def observe(self, state: LowState, cmd: np.ndarray, last_action: np.ndarray, contact: np.ndarray) -> np.ndarray:
        """o_t (49,) float32 from a LowState, scaled as in training, before any encoder fault (the env's definition,
        :func:`ftnet.envs.layout.compose_policy_obs`, in float32 as sim-to-sim computes it)."""
        f32 = np.float32
        quat = np.asarray(state.quaternion, dtype=f32)[None]
        gravity = quat_rotate_inverse(quat, self._gravity)[0]  # projected gravity, trunk frame
        return compose_policy_obs(self.obs_cfg, np.asarray(state.gyroscope, dtype=f32), gravity,
                                  np.asarray(cmd, dtype=f32), np.asarray(state.q, dtype=f32),
                                  np.asarray(state.dq, dtype=f32), last_action, np.asarray(contact), self.default32,
                                  self._cmd_scale)


class CommandFaults:
    """Faults commanded to a healthy robot (Sec. IV's hardware failures), as :class:`ftnet.envs.faults.FaultState`
    evaluates them for one world at policy step k: a weak motor (Eq. 7) has strength alpha from its onset step
    round(onset_s / dt) on, 1 before. Weak motors are computed here in numpy (the robot's runtime has no torch); the
    other kinds (intermittent motors, encoder faults) go through FaultState itself, which needs torch. A lock
    cannot be commanded to a healthy motor."""

    def __init__(self, specs: list[FaultSpec], dt: float) -> None:
        for spec in specs:
            if spec.kind == "lock":
                raise ValueError("a lock cannot be commanded to a healthy motor: --fault LEG_JOINT=lock is for the "
                                 "simulated robot (python -m ftnet.deploy.sim_robot --fault)")
        self.specs = list(specs)
        self.encoder_faults = any(s.kind.startswith("enc_") for s in specs)
        self._state = None
        if any(s.kind != "weak" for s in specs):
            torch = _torch()
            if torch is None:
                kinds = sorted({s.kind for s in specs if s.kind != "weak"})
                raise ValueError(f"commanded {', '.join(kinds)} faults need torch (the onboard runtime commands weak "
                                 "motors, ALPHA faults, alone)")
            from ftnet.envs.faults import FaultState

            self.torch, self._state = torch, FaultState(1, "cpu", dt)
            self._state.set_scripted(self.specs)
            self.generator = torch.Generator().manual_seed(0)
        # alpha in float32, as the fault model holds it (a commanded 0.3 scales the gains by float32(0.3))
        alpha, onset = np.ones(go1.NUM_JOINTS, dtype=np.float32), np.full(go1.NUM_JOINTS, np.iinfo(np.int64).max)
        for s in specs:  # a joint named twice keeps the later fault, as FaultState's script does
            if s.kind == "weak":
                alpha[s.joint], onset[s.joint] = s.alpha, int(round(s.onset_s / dt))
        self._alpha, self._onset = alpha, onset
        self.strength = np.ones(go1.NUM_JOINTS)

    def restart(self) -> None:
        """The policy starts again: every fault from its onset."""
        if self._state is not None:
            self._state.restart(self.torch.ones(1, dtype=self.torch.bool))

    def update(self, k: int, q: np.ndarray) -> np.ndarray:
        """The motor strengths (12,) in force at policy step ``k``, the joints at ``q``."""
        if self._state is None:
            self.strength = np.where(k >= self._onset, self._alpha, np.float32(1.0)).astype(np.float64)
        else:
            t = self.torch
            self._state.update(t.tensor([k]), t.tensor(q, dtype=t.float32)[None], self.generator)
            self.strength = self._state.strength[0].double().numpy()
        return self.strength

    def corrupt(self, o: np.ndarray, k: int, q: np.ndarray, default32: np.ndarray, pos_scale: float) -> np.ndarray:
        """o_t with the encoder faults in force at step ``k`` (FaultState.corrupt)."""
        if not self.encoder_faults:
            return o
        t = self.torch
        out = self._state.corrupt(t.from_numpy(o)[None], t.tensor([k]), t.tensor(q, dtype=t.float32)[None],
                                  t.from_numpy(default32), pos_scale, self.generator)
        return out[0].numpy()


@dataclass
class Timing:
    """One activity's measured periods (s)."""

    periods: list = field(default_factory=list)
    _last: float | None = None

    def tick(self, now: float) -> None:
        if self._last is not None:
            self.periods.append(now - self._last)
        self._last = now

    def summary(self) -> dict:
        if not self.periods:
            return {"rate_hz": None, "period_s": None, "jitter_s": None, "max_period_s": None, "samples": 0}
        p = np.asarray(self.periods)
        return {"rate_hz": float(1.0 / p.mean()), "period_s": float(p.mean()), "jitter_s": float(p.std()),
                "max_period_s": float(p.max()), "samples": int(p.size)}


class Controller:
    """The state machine, the latest state and command, the history and the latent, the safety rules, the log.
    Thread-safe: the three activities call :meth:`comm`, :meth:`policy_step` and :meth:`adaptor_step`."""

    def __init__(self, bundle: PolicyBundle, cfg: DeployCfg = DeployCfg(), cmd=(0.0, 0.0, 0.0),
                 faults: list[FaultSpec] | None = None, duration: float | None = None, use_remote: bool = True,
                 log_every: int = 1) -> None:
        self.bundle, self.cfg, self.duration, self.use_remote = bundle, cfg, duration, use_remote
        self.cmd = np.asarray(cmd, dtype=np.float64)
        self.lock = threading.RLock()
        self.mode = "passive"
        self.states = ["passive"]
        self.events: list[dict] = []
        self.state: LowState | None = None
        self._tick, self._tick_time = None, None
        self.t = 0.0  # the clock (wall or virtual), s
        self.targets = bundle.default.copy()
        self._standup_from = None
        self._mode_since = 0.0
        self.action = np.zeros(go1.NUM_JOINTS, dtype=np.float32)
        self.history: np.ndarray | None = None
        self.latent: np.ndarray | None = None
        self.policy_steps = 0
        self._last_action_t = None
        self.faults = CommandFaults(list(faults or []), 1.0 / cfg.policy_hz)
        self.fault_specs = list(faults or [])
        self.strength = np.ones(go1.NUM_JOINTS)
        self.odometry = LegOdometry()
        self.records: list[dict] = []
        self.timing = {"comm": Timing(), "policy": Timing(), "adaptor": Timing()}
        self.log_every = max(1, int(log_every))
        self.contacts = cfg.contacts or FootCalibration.uniform(cfg.foot_raw_per_newton,
                                                                 bundle.obs_cfg.contact_threshold)
        n = int(2.0 * cfg.comm_hz)  # the last 2 s of foot readings while passive and while standing: calibration
        self.foot_samples = {"passive": collections.deque(maxlen=n), "stand": collections.deque(maxlen=n)}
        self._remote_prev: frozenset = frozenset()
        self._sticks_live = False
        self._finishing = False
        self.sent = 0
        self.done = False
        self.record_sink = None
        """Called with every record as it is made (:func:`run_realtime`'s ``log_file`` writer)."""
        self.reordered = 0
        """States that arrived after a newer one (their tick older) and were left out."""
        self.runtime: dict = {}
        """How :func:`run_realtime` ran (torch's threads, the collector, the watchdog's limits)."""
        self.no_state = False
        """Set by :func:`run_realtime` when no state came at all."""

    # --- the state machine ------------------------------------------------------------------------------------
    def _enter(self, mode: str, why: str = "") -> None:
        if mode == self.mode:
            return
        self.mode, self._mode_since = mode, self.t
        self.states.append(mode)
        self.events.append({"t": self.t, "state": mode, "why": why})
        if mode == "standup" and self.state is not None:
            self._standup_from = self.state.q.copy()
        if mode == "policy":
            self.policy_start = self.t
            self._policy_t0 = None  # the first policy step's time: the faults' onsets count from it
            self.faults.restart()

    def start(self, why: str = "operator") -> None:
        """The operator's start: passive -> stand up; standing -> policy."""
        with self.lock:
            if self.mode == "passive" and self.state is not None:
                self._enter("standup", why)
            elif self.mode == "stand":
                self._enter("policy", why)

    def calibrate_contacts(self) -> FootCalibration:
        """Fit the feet (:func:`ftnet.deploy.contacts.fit`) from the last 2 s passive (the robot hung up) and the last
        2 s standing (on the ground), and use the fit from now on. Raises ValueError without both."""
        with self.lock:
            air, standing = list(self.foot_samples["passive"]), list(self.foot_samples["stand"])
        if len(air) < 100 or len(standing) < 100:
            raise ValueError("calibration needs 2 s passive with the robot hung up, then 2 s standing on the ground "
                             f"(have {len(air)} and {len(standing)} states)")
        cal = fit(np.array(air), np.array(standing), self.bundle.obs_cfg.contact_threshold)
        with self.lock:
            self.contacts = cal
        return cal

    def finish(self, why: str) -> None:
        """End the run gently: a walking robot goes to the standing pose, holds it ``hold_s``, then damps (and the
        run is done half a second later); from any other state, damping at once."""
        with self.lock:
            self._finishing = True
            self._enter("stand" if self.mode == "policy" else "damping", why)

    def stop(self, why: str = "operator") -> None:
        """Stop: damping, for good."""
        with self.lock:
            self._enter("damping", why)

    def trip(self, why: str) -> None:
        """A safety rule fired: damping."""
        with self.lock:
            if self.mode != "damping":
                self.events.append({"t": self.t, "safety": why})
            self._enter("damping", f"safety: {why}")

    # --- communication ----------------------------------------------------------------------------------------
    def on_state(self, state: LowState | None, now: float) -> None:
        """A new state (or None: nothing came this cycle); the safety checks on it."""
        with self.lock:
            self.t = now
            if state is not None and self._tick is not None and state.tick < self._tick:
                self.reordered += 1  # an older state overtaken by a newer one on the way: not the newest
                state = None
            if state is not None:
                if self._tick is None or state.tick != self._tick:
                    self._tick, self._tick_time = state.tick, now
                self.state = state
                if self.mode in self.foot_samples:
                    self.foot_samples[self.mode].append(state.foot_force.copy())
                if self.use_remote:
                    self._remote(decode_remote(state.remote))
            if self.mode in ("damping", "passive"):
                return
            if self._tick_time is None or now - self._tick_time > self.cfg.safety.stale_s:
                self.trip(f"stale state: the robot's tick has not advanced for {self.cfg.safety.stale_s:.2f} s")
                return
            st = self.state
            # the range rule from the standing pose on: a stand-up starts wherever the robot lies, which a fall or a
            # passive drop can leave past the SDK's limits (a collapsed simulated robot's thigh at 3.2 rad)
            q = st.q if self.mode in ("stand", "policy") else None
            why = check_state(st.dq, st.quaternion, self.cfg.safety, q=q, temperature=st.temperature, soc=st.soc,
                              motor_mode=st.mode)
            if why:
                self.trip(why)

    def _remote(self, r) -> None:
        """The remote, every state: the e-stop (L2 + B, or select); the start chord (:data:`START_CHORD`, pressed
        together: passive -> stand up, standing -> policy); and the sticks, read at every state once the policy
        runs: from the first time one leaves its deadband, the sticks are the command, and a released stick
        commands 0 (the ``cmd`` given at the start holds only until then)."""
        pressed = r.buttons - self._remote_prev
        self._remote_prev = r.buttons
        if {"L2", "B"} <= r.buttons or "select" in pressed:
            self.stop("remote: e-stop")
        elif START_CHORD <= r.buttons and pressed & START_CHORD:
            self.start("remote: start")
        if self.mode == "policy":
            mx, db = self.cfg.max_cmd, self.cfg.stick_deadband
            sticks = np.array([r.ly * mx[0], -r.lx * mx[1], -r.rx * mx[2]])
            sticks[np.abs(np.array([r.ly, r.lx, r.rx])) < db] = 0.0
            self._sticks_live = self._sticks_live or bool(np.any(sticks != 0.0))
            if self._sticks_live:
                self.cmd = sticks

    def command(self) -> LowCmd:
        """The command for this communication cycle (every cycle sends one)."""
        with self.lock:
            b, c, st = self.bundle, LowCmd(), self.state
            if self.mode == "passive" or st is None:
                c.mode[:] = MODE_SERVO  # zero torque: Kp = Kd = tau = 0
                return c
            c.mode[:] = MODE_SERVO
            if self.mode == "damping":
                c.q[:] = st.q
                c.kd[:] = self.cfg.damping_kd
                return c
            if self.mode == "standup":
                s = min(1.0, (self.t - self._mode_since) / max(self.cfg.standup_s, 1e-9))
                s = 0.5 - 0.5 * math.cos(math.pi * s)  # smooth at both ends
                q_des = (1.0 - s) * self._standup_from + s * b.default
                if self.t - self._mode_since >= self.cfg.standup_s:
                    self._enter("stand", "standing")
            elif self.mode == "stand":
                q_des = b.default.copy()
            else:
                q_des = self.targets
            kp, kd = b.kp.copy(), b.kd.copy()
            c.q[:] = clamp_targets(q_des, st.q, st.dq, kp, kd, limit=EFFORT * self.cfg.safety.torque_fraction,
                                   sdk_limits=self.cfg.safety.sdk_limits)
            if self.mode == "policy":  # faults on hardware: that motor's Kp, Kd and tau scaled by alpha
                kp, kd = kp * self.strength, kd * self.strength
            if self.cfg.dry_run:  # the targets are computed and logged, the motors get no gain
                kp, kd = np.zeros_like(kp), np.zeros_like(kd)
            c.kp[:], c.kd[:] = kp, kd
            return c

    def comm(self, link, now: float, reply_timeout: float | None = None) -> None:
        """One communication cycle. Real time: the newest state in, the checks, the command out. Lockstep
        (``reply_timeout`` given): the command out, then its answer waited for (up to ``reply_timeout`` s; a
        lockstep robot steps once per command), then the checks."""
        self.timing["comm"].tick(now)
        if reply_timeout is None:
            self.on_state(link.recv(), now)
            self._auto(now)
            link.send(self.command())
        else:
            self._auto(now)
            link.send(self.command())
            self.on_state(link.wait(reply_timeout), now)
        self.sent += 1

    def _auto(self, now: float) -> None:
        """``duration`` runs: start, stand up, hold, run the policy for ``duration`` s, then damp; and the end that
        :meth:`finish` began."""
        with self.lock:
            if self.mode == "damping" and now - self._mode_since >= 0.5:  # whatever damped it: the run is over
                self.done = True
                return
            if self._finishing:
                if self.mode == "stand" and now - self._mode_since >= self.cfg.hold_s:
                    self._enter("damping", "finish: standing held")
                return
        if self.duration is None:
            return
        with self.lock:
            if self.mode == "passive" and self.state is not None:
                self._enter("standup", "duration: start")
            elif self.mode == "stand" and now - self._mode_since >= self.cfg.hold_s:
                self._enter("policy", "duration: standing held")
            elif self.mode == "policy" and now - self.policy_start >= self.duration:
                self._enter("damping", f"duration: {self.duration:g} s of policy")

    # --- policy and adaptor -----------------------------------------------------------------------------------
    def adaptor_step(self, now: float) -> None:
        """e = E_phi(history), swapped in whole (the policy step reads either the old or the new one)."""
        with self.lock:
            history = self.history  # never written in place: each policy step makes a new array
        if history is None:
            return
        self.timing["adaptor"].tick(now)
        latent = self.bundle.adaptor(history[None])
        with self.lock:
            self.latent = latent

    def policy_step(self, now: float) -> None:
        """One policy step: o_t, pi(o_t, e), new targets; the deadline check; a log record. The lock is held only
        to read the newest state and to write the new targets: o_t and both networks run outside it, so the
        communication cycle never waits on inference."""
        with self.lock:
            if self.mode != "policy":
                self._last_action_t = None
                return
            st, cmd, last_action, history, latent = self.state, self.cmd.copy(), self.action, self.history, self.latent
            self.timing["policy"].tick(now)
            if self._policy_t0 is None:
                self._policy_t0 = now
            k = int(round((now - self._policy_t0) * self.cfg.policy_hz))
        b = self.bundle
        # in raw units: a force above the env's threshold (the simulated robot rounds its raw readings up)
        contact = self.contacts.contact(st.foot_force)
        o = b.observe(st, cmd, last_action, contact)
        strength = self.faults.update(k, st.q)  # this thread's alone
        o = self.faults.corrupt(o, k, st.q, b.default32, b.obs_cfg.dof_pos_scale)
        o = np.clip(o, np.float32(-b.obs_cfg.clip), np.float32(b.obs_cfg.clip))
        if history is None:  # no past yet: its first observation stands in, as in the env
            history = np.repeat(o[None], b.history_length, axis=0)
            latent = b.adaptor(history[None])
        action = b.actor(o[None], latent)[0]
        if not bool(np.isfinite(action).all()):
            self.trip("non-finite action")
            return
        action = np.clip(action, np.float32(-b.clip_actions), np.float32(b.clip_actions))
        # q_d = q_default + action_scale * a in float32, as the env computes it (the wire carries float32 too)
        targets = (b.default32 + np.float32(b.action_scale) * action).astype(np.float64)
        with self.lock:
            if self.mode != "policy":  # stopped while it computed: the targets are not used
                return
            self.strength, self.action, self.targets = strength, action, targets
            self.history = np.concatenate([o[None], history[:-1]])
            if self.latent is None:
                self.latent = latent
            self._last_action_t = now
            t0 = self._policy_t0
        # the odometry and the log are this thread's own: outside the lock too
        stance = self.contacts.newtons(st.foot_force) > self.cfg.stance_newton  # loaded: not slipping
        vx = self.odometry.update(st.q, st.quaternion, stance, 1.0 / self.cfg.policy_hz)
        if self.policy_steps % self.log_every == 0:
            self._record({
                "t": now - t0, "k": k, "state": "policy", "cmd": cmd.tolist(),
                "obs": o.tolist(), "e_phi": latent[0].tolist(), "action": action.tolist(),
                "targets": targets.tolist(), "alpha": strength.tolist(),
                "q": st.q.tolist(), "dq": st.dq.tolist(), "quaternion": st.quaternion.tolist(),
                "foot_force_raw": st.foot_force.tolist(), "contacts": contact.astype(int).tolist(),
                "tau_est": st.tau_est.tolist(), "tick": int(st.tick), "vx_odometry": vx,
                "height_est": trunk_height(st.q, st.quaternion, contact), "tilt": tilt(st.quaternion),
                "base_lin_vel": [vx, 0.0, 0.0]})
        self.policy_steps += 1

    def _record(self, record: dict) -> None:
        self.records.append(record)
        if self.record_sink is not None:
            self.record_sink(record)

    def check_deadline(self, now: float) -> None:
        """Damp when the policy has produced no action for ``deadline_periods`` of its periods."""
        with self.lock:
            if self.mode == "policy" and self._last_action_t is not None and \
                    now - self._last_action_t > self.cfg.safety.deadline_periods / self.cfg.policy_hz:
                self.trip(f"missed policy deadline: no action for {now - self._last_action_t:.3f} s")


# --- the schedules -----------------------------------------------------------------------------------------------
def run_lockstep(ctrl: Controller, link, comm_hz: float, max_s: float, reply_timeout: float = 2.0,
                 on_tick=None) -> None:
    """The schedule on a virtual clock, one thread: every ``1 / comm_hz`` s of virtual time, in this order, the
    adaptor (when due), the policy (when due), one communication cycle that waits for the robot's answer (a
    lockstep simulated robot steps its physics once per command). ``comm_hz`` must be a multiple of the policy's
    and the adaptor's rates. Ends when the controller is done or after ``max_s`` virtual seconds."""
    cfg = ctrl.cfg
    per_policy = comm_hz / cfg.policy_hz
    per_adaptor = comm_hz / cfg.adaptor_hz
    if abs(per_policy - round(per_policy)) > 1e-9 or abs(per_adaptor - round(per_adaptor)) > 1e-9:
        raise ValueError(f"lockstep: comm_hz {comm_hz:g} must be a multiple of policy_hz {cfg.policy_hz:g} and "
                         f"adaptor_hz {cfg.adaptor_hz:g}")
    per_policy, per_adaptor = int(round(per_policy)), int(round(per_adaptor))
    policy_tick0 = None
    for i in range(int(round(max_s * comm_hz))):
        now = i / comm_hz
        ctrl.t = now
        if ctrl.mode == "policy":
            if policy_tick0 is None:
                policy_tick0 = i
            j = i - policy_tick0
            if j % per_adaptor == 0 and j > 0:
                ctrl.adaptor_step(now)
            if j % per_policy == 0:
                ctrl.policy_step(now)
        ctrl.comm(link, now, reply_timeout=reply_timeout)
        if on_tick is not None:
            on_tick(i, now)
        if ctrl.done:
            return


def _realtime_thread(priority: int) -> str:
    """SCHED_FIFO at ``priority`` for the calling thread: "granted (priority N)" or why not."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))  # 0: the calling thread (Linux)
        return f"granted (priority {int(priority)})"
    except (AttributeError, OSError) as e:
        return f"not granted ({e})"


def _libc():
    import ctypes

    return ctypes.CDLL(None, use_errno=True)


def _lock_memory() -> str:
    """mlockall(MCL_CURRENT | MCL_FUTURE): "granted" or why not."""
    try:
        import ctypes

        libc = _libc()
        if libc.mlockall(1 | 2) != 0:
            return f"not granted ({os.strerror(ctypes.get_errno())})"
        return "granted"
    except (OSError, AttributeError) as e:
        return f"not granted ({e})"


@contextlib.contextmanager
def collector_off():
    """Python's garbage collector frozen and off while a real-time loop runs in this process (the runtime's threads;
    the simulated robot's physics, wherever it runs on the wall clock): a full collection of a large heap stops every
    thread (a test process's took 0.6 s). What exists on entry is never scanned again; reference counting still
    frees what the loops drop."""
    was_on = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.unfreeze()
        if was_on:
            gc.enable()


_END = object()
"""The log writer's last item."""


def run_realtime(ctrl: Controller, link, max_s: float | None, keyboard=None, no_state_s: float = 3.0,
                 status=None, status_every_s: float = 0.5, log_file: str | Path | None = None,
                 rt_priority: int | None = None) -> None:
    """The three activities as threads on the wall clock (communication at ``comm_hz``, the policy, the adaptor),
    each sleeping to its next period; the main thread watches the policy's deadline and SIGINT, and calls
    ``status(ctrl)`` every ``status_every_s``. Ends when the controller is done; on Ctrl-C (damping first); when no
    state has come in ``no_state_s`` s (``ctrl.no_state`` set); after ``max_s`` s (None: never) through
    :meth:`Controller.finish`: a walking robot stands, then damps.

    The watchdog (this thread): a thread that dies (an exception) or whose loop stops beating for longer than its
    limit (communication: ``stale_s``; the policy and the adaptor: ``deadline_periods`` of their periods, while the
    policy runs) trips damping; if it is the communication thread, this thread sends the damping itself at the
    communication rate for half a second, a path that does not depend on the dead one. For the run torch uses one
    thread and Python's garbage collector is frozen and off (``ctrl.runtime`` says so, in summary.json).

    ``rt_priority``: where the OS allows, the communication thread runs under SCHED_FIFO at that priority and the
    process's memory is locked (``mlockall``), so that neither another process nor a page fault delays a command;
    what was granted, or why not, is in ``ctrl.runtime``.

    ``log_file``: every policy step's record goes there as it is made, one JSON line each, written by a thread of
    its own and flushed every half second, so that a crash or a second Ctrl-C keeps what ran."""
    cfg = ctrl.cfg
    stop = threading.Event()
    t0 = time.monotonic()
    beats = {"comm": t0, "policy": t0, "adaptor": t0}
    errors: dict[str, str] = {}

    def loop(name: str, period: float, body) -> None:
        if name == "comm" and rt_priority is not None:
            ctrl.runtime["comm_sched_fifo"] = _realtime_thread(rt_priority)
        nxt = time.monotonic()
        try:
            while not stop.is_set():
                body(time.monotonic() - t0)
                beats[name] = time.monotonic()
                nxt += period
                delay = nxt - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                else:
                    nxt = time.monotonic()  # late: the next period starts now
        except BaseException as e:  # the watchdog sees the thread gone and says why
            errors[name] = f"{type(e).__name__}: {e}"

    limits = {"comm": cfg.safety.stale_s, "policy": cfg.safety.deadline_periods / cfg.policy_hz,
              "adaptor": cfg.safety.deadline_periods / cfg.adaptor_hz}
    bodies = {"comm": (1.0 / cfg.comm_hz, lambda now: ctrl.comm(link, now)),
              "policy": (1.0 / cfg.policy_hz, ctrl.policy_step), "adaptor": (1.0 / cfg.adaptor_hz, ctrl.adaptor_step)}
    threads = {name: threading.Thread(target=loop, args=(name, *b), daemon=True, name=f"ftnet-{name}")
               for name, b in bodies.items()}
    torch = _torch() if ctrl.bundle.backend == "torchscript" else None
    threads_before = torch.get_num_threads() if torch is not None else None
    if torch is not None:
        torch.set_num_threads(1)  # a many-threaded op can take 50 ms under load; one thread, 0.1 ms
    quiet = contextlib.ExitStack()
    quiet.enter_context(collector_off())  # no collector pause mid-run
    ctrl.runtime = {"python": platform.python_version(), "backend": ctrl.bundle.backend,
                    "torch_threads": 1 if torch is not None else None,
                    "gc": "frozen and off during the run", "watchdog_limits_s": limits}
    if rt_priority is not None:
        ctrl.runtime["mlockall"] = _lock_memory()
    writer = None
    if log_file is not None:
        lines: queue.SimpleQueue = queue.SimpleQueue()
        ctrl.record_sink = lines.put  # the policy thread only hands the record over

        def write() -> None:
            with open(log_file, "w") as f:
                last_flush = time.monotonic()
                while True:
                    try:
                        r = lines.get(timeout=0.1)
                    except queue.Empty:
                        r = None
                    if r is _END:
                        break
                    if r is not None:
                        f.write(json.dumps(r) + "\n")
                    if time.monotonic() - last_flush > 0.5:
                        f.flush()
                        last_flush = time.monotonic()
        writer = threading.Thread(target=write, daemon=True, name="ftnet-log")
        writer.start()
    for th in threads.values():
        th.start()
    next_status = 0.0
    finishing_since = None

    def watchdog(now_abs: float) -> str | None:
        for name, th in threads.items():
            if not th.is_alive():
                return f"watchdog: the {name} thread died ({errors.get(name, 'no error')})"
            if (name == "comm" or ctrl.mode == "policy") and now_abs - beats[name] > limits[name] and \
                    now_abs - t0 > 1.0:
                return f"watchdog: the {name} thread missed its beat by {now_abs - beats[name]:.3f} s"
        return None

    try:
        while not ctrl.done:
            time.sleep(0.01)
            now = time.monotonic() - t0
            why = watchdog(time.monotonic())
            if why:
                ctrl.trip(why)
                if why.startswith("watchdog: the comm"):  # send the damping from here, without that thread
                    end = time.monotonic() + 0.5
                    while time.monotonic() < end:
                        try:
                            link.send(ctrl.command())
                        except Exception as e:  # nothing else can reach the robot: say so
                            ctrl.events.append({"t": now, "safety": f"watchdog: damping not sent ({e})"})
                            break
                        time.sleep(1.0 / cfg.comm_hz)
                    break
                if ctrl.mode == "damping" and now - ctrl._mode_since >= 0.5:
                    break
            ctrl.check_deadline(now)
            if keyboard is not None:
                keyboard(ctrl)
            if status is not None and now >= next_status:
                status(ctrl)
                next_status = now + status_every_s
            if ctrl.state is None and now > no_state_s:
                ctrl.no_state = True
                break
            if max_s is not None and now >= max_s and finishing_since is None:
                ctrl.finish(f"max_s: {max_s:g} s")
                finishing_since = now
            if finishing_since is not None and now - finishing_since > cfg.hold_s + 2.0:
                break  # the gentle end did not complete (no state): the finally below damps
    except KeyboardInterrupt:
        ctrl.stop("SIGINT")
        end = time.monotonic() + 0.5  # keep sending damping for a moment before the threads stop
        while time.monotonic() < end:
            time.sleep(0.01)
    finally:
        if ctrl.mode != "damping":
            ctrl.stop("end of run")
            time.sleep(0.2)
        stop.set()
        for th in threads.values():
            th.join(timeout=1.0)
        if ctrl.runtime.get("mlockall") == "granted":
            _libc().munlockall()
        if writer is not None:
            ctrl.record_sink = None
            lines.put(_END)
            writer.join(timeout=5.0)
        if torch is not None:
            torch.set_num_threads(threads_before)
        quiet.close()


def summary(ctrl: Controller, fell_cfg: tuple[float, float, float] = (0.18, 0.6, 3.0)) -> dict:
    """The run in one dict: the states in order, each activity's measured rate, the safety events, whether it fell
    and how far it walked (leg odometry). ``fell``: the env's evaluation criteria from the robot's own sensors, a
    trunk height (above its stance feet) below ``min_height`` or a tilt past ``max_tilt`` for longer than
    ``recovery_s`` while the policy ran, or at its end, or a safety trip on tilt."""
    min_height, max_tilt, recovery_s = fell_cfg
    dt = 1.0 / ctrl.cfg.policy_hz * ctrl.log_every
    down, longest, last_down = 0.0, 0.0, False
    for r in ctrl.records:
        h = r["height_est"]
        bad = (h is not None and h < min_height) or r["tilt"] > max_tilt
        down = down + dt if bad else 0.0
        longest = max(longest, down)
        last_down = bad
    tilt_trip = any("tilt" in e.get("safety", "") for e in ctrl.events)
    fell = bool(longest > recovery_s or last_down or tilt_trip)
    return {"fell": fell, "distance_m": ctrl.odometry.distance_m, "states": ctrl.states,
            "policy_s": ctrl.records[-1]["t"] if ctrl.records else 0.0, "policy_steps": ctrl.policy_steps,
            "safety_events": [e for e in ctrl.events if "safety" in e], "events": ctrl.events,
            "faults": [asdict(f) for f in ctrl.fault_specs],
            "rate_hz": {k: v.summary()["rate_hz"] for k, v in ctrl.timing.items()},
            "timing": {k: v.summary() for k, v in ctrl.timing.items()},
            "longest_down_s": longest, "commands_sent": ctrl.sent, "runtime": ctrl.runtime,
            "policy": str(ctrl.bundle.path), "dry_run": ctrl.cfg.dry_run, "reordered_states": ctrl.reordered}


EXIT_CODES = {"walked": 0, "stopped by the operator": 3, "stopped by a safety rule": 4, "fell": 5,
              "no state": 6, "rates below target": 7, "not started": 8}
"""deploy.py's exit status for each ending (:func:`outcome`); 2 is a bad command line."""


def outcome(ctrl: Controller, result: dict, min_rate_share: float = 0.9) -> tuple[str, str]:
    """(the ending, a one-line reason) of a finished run, the first that applies of: no state ever came; the robot
    fell; a safety rule damped it (which); a rate (communication, policy) below ``min_rate_share`` of its target;
    the operator stopped it (keyboard, remote, Ctrl-C); else it walked (its ``duration`` or ``max_s`` ran out)."""
    if ctrl.no_state or ctrl.state is None:
        return "no state", "no state from the robot: nothing arrived"
    if "policy" not in ctrl.states:
        damped = [e.get("safety") or e["why"] for e in ctrl.events if "safety" in e or e.get("state") == "damping"]
        return "not started", f"the policy never ran (states {' > '.join(ctrl.states)})" + (
            f": {damped[0]}" if damped else "")
    if result["fell"]:
        return "fell", f"fell after {result['policy_s']:.1f} s of policy"
    if result["safety_events"]:
        return "stopped by a safety rule", f"stopped by a safety rule: {result['safety_events'][0]['safety']}"
    targets = {"comm": ctrl.cfg.comm_hz, "policy": ctrl.cfg.policy_hz}
    for k, hz in targets.items():
        t = result["timing"][k]
        if t["samples"] >= 50 and t["rate_hz"] < min_rate_share * hz:
            return "rates below target", f"{k} ran at {t['rate_hz']:.0f} Hz, below {min_rate_share:.0%} of {hz:g} Hz"
    stops = [e["why"] for e in ctrl.events if e.get("state") == "damping"]
    why = stops[0] if stops else "end of run"
    if why.startswith(("keyboard", "remote", "SIGINT")):
        return "stopped by the operator", f"stopped by the operator ({why})"
    return "walked", f"walked: {result['policy_s']:.1f} s of policy, {result['distance_m']:.2f} m ({why})"


def status_line(ctrl: Controller) -> str:
    """The operator's live readout: state, the robot's tick, each activity's rate over its last second, the command,
    the adaptor's latent (its norm: 0 until E_phi has run) and the last safety event."""
    with ctrl.lock:
        st, mode, cmd, latent = ctrl.state, ctrl.mode, ctrl.cmd.copy(), ctrl.latent
        last = next((e["safety"] for e in reversed(ctrl.events) if "safety" in e), "-")
    rates = []
    for k, t in ctrl.timing.items():
        recent = t.periods[-int(ctrl.cfg.comm_hz if k == "comm" else 50):]
        rates.append(f"{k} {1.0 / np.mean(recent):.0f}" if recent else f"{k} -")
    e = "-" if latent is None else f"{float(np.linalg.norm(latent)):.2f}"
    tick = "-" if st is None else str(st.tick)
    if ctrl.cfg.dry_run:
        mode = f"DRY {mode}"
    return (f"{mode:8s} tick {tick:>10s} | {' '.join(rates)} Hz | cmd {cmd[0]:+.2f} {cmd[1]:+.2f} {cmd[2]:+.2f} | "
            f"|e_phi| {e} | last safety: {last}")
