"""Sim-to-sim: an exported FT-Net policy (adaptor.pt + actor.pt) driven in MuJoCo's C engine on the CPU.

    python -m ftnet.evaluation.sim2sim --export DIR [--task go1_ft] [--cmd 0.35,0,0] [--fault FR_calf=0.0@5] [--seconds 20]
                            [--adaptor_every 2] [--trials 64 [--trial_fault LEG_calf=lock] [--onset_spread_s 0.5]]
                            [--terrain flat|task|KIND] [--json out.json]

The same scene (``robots/go1/go1.xml`` plus a ground: flat by default, as ``python -m ftnet.eval``'s protocols,
so that the rates compare; ``--terrain task`` for the task's own training ground) is stepped with
``mujoco.mj_step`` at dt = 0.005,
the policy at 50 Hz (4 physics steps per action), observations built by the env's own definition of o_t
(:func:`ftnet.envs.layout.compose_policy_obs`) from MuJoCo's state and touch sensors. The adaptor can run at a
lower rate than the policy (``--adaptor_every k``: e_phi refreshed every k policy steps), as in the paper's
multi-threaded deployment (Fig. 2). Faults (``--fault``, every kind of :mod:`ftnet.envs.faults`) are evaluated by the
env's own :class:`ftnet.envs.faults.FaultState` and written into the C model as the env writes them into mujoco_warp's:
gains and effort limits (Eq. 7), constraint C (Eq. 9) and locks by the joint ranges, encoder faults into o_t. With
``--trials`` it reports SsR (zero command) and FTL (walking command) over trials cycling the failure over the four
legs (``--trial_fault``, its ``LEG`` replaced by FR, FL, RR, RL in turn; default ``LEG_calf=0.0``, a complete calf
failure), with the criteria and onsets of :mod:`ftnet.evaluation.protocols` (upright: the trunk at least 0.18 m up,
tilted at most 0.6 rad, not lying on the ground; a single run fell when it was not upright for longer than the
recovery window or at its end). ``--model menagerie`` runs the policy on a robot with other physics than it was
trained on (:data:`ftnet.envs.scene.MODEL_VARIANTS`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path
from typing import get_args

import mujoco
import numpy as np
import torch

from ftnet import cli
from ftnet import go1
from ftnet.evaluation.protocols import EvalCfg, fault_tolerant, onset_steps, per_leg, rate_with_interval
from ftnet.config import FaultCfg, TerrainKind
from ftnet.envs.faults import FAULT_SYNTAX, FaultSpec, FaultState, MjJointLimits, parse_faults
from ftnet.envs.math import quat_rotate_inverse, quat_yaw
from ftnet.envs.layout import compose_policy_obs
from ftnet.envs.scene import MODEL_VARIANTS, build_scene
from ftnet.envs.terrain import Terrain


class Sim2Sim:
    """One Go1 in MuJoCo C, driven by an exported adaptor + actor."""

    def __init__(self, export_dir: str | Path, task, adaptor_every: int = 1, seed: int = 0,
                 model: str = "ftnet") -> None:
        export_dir = Path(export_dir)
        self.adaptor = torch.jit.load(str(export_dir / "adaptor.pt"))
        self.actor = torch.jit.load(str(export_dir / "actor.pt"))
        self.cfg = task.env
        self.obs_cfg = task.env.observations
        self.faults_cfg: FaultCfg = task.env.faults
        self.history_length = self.obs_cfg.history_length or 30
        self.adaptor_every = max(1, int(adaptor_every))
        self.terrain = Terrain(task.env.terrain)
        self.model = build_scene(self.terrain, variant=model)
        self.data = mujoco.MjData(self.model)
        # the policy's 50 Hz whatever the model's timestep (the menagerie variant's 0.002 s: 10 steps an action)
        self.decimation = max(1, int(round(task.env.policy_dt / self.model.opt.timestep)))
        self.dt = self.model.opt.timestep * self.decimation
        self.rng = np.random.default_rng(seed)
        m = self.model
        self._gain0 = m.actuator_gainprm[:, 0].copy()
        self._bias0 = m.actuator_biasprm[:, :3].copy()
        self._force0 = m.actuator_forcerange.copy()
        self._limits = MjJointLimits(m)
        self._calf_jnt = [self._limits.joints[j] for j in go1.CALF_JOINTS]
        self.faults = FaultState(1, "cpu", self.dt)
        self.generator = torch.Generator().manual_seed(seed)
        adr = {m.sensor(i).name: int(m.sensor_adr[i]) for i in range(m.nsensor)}
        self._foot_adr = [adr[s] for s in go1.FOOT_TOUCH_SENSORS]
        self._trunk_adr = [adr[s] for s in ("trunk_touch", "head_touch")]
        self.default = torch.tensor(go1.DEFAULT_JOINT_POS)
        oc = self.obs_cfg
        self.command_scale = torch.tensor([oc.lin_vel_scale, oc.lin_vel_scale, oc.ang_vel_scale])
        self._gravity = torch.tensor([[0.0, 0.0, -1.0]])
        self._gravity_np = self._gravity.numpy()

    def ground(self, xy) -> float:
        """The terrain's height under ``xy`` (m)."""
        return float(self.terrain.height_at(torch.as_tensor(np.asarray(xy)[None], dtype=torch.float32))[0])

    def _joint_angles(self) -> torch.Tensor:
        return torch.as_tensor(self.data.qpos[7:19], dtype=torch.float32).unsqueeze(0)

    def apply_faults(self, step: int) -> np.ndarray:
        """The faults in force at policy step ``step`` of the trial into the C model, as :class:`ftnet.envs.faults.
        MotorFaults` writes them into mujoco_warp's: strengths into the gains and effort limits (Eq. 7), constraint
        C (Eq. 9) and locks into the joint ranges and limit parameters. Returns the strengths (12,)."""
        f, m = self.faults, self.model
        f.update(torch.tensor([step]), self._joint_angles(), self.generator)
        strength = f.strength[0].double().numpy()
        m.actuator_gainprm[:, 0] = strength * self._gain0
        m.actuator_biasprm[:, :3] = strength[:, None] * self._bias0
        m.actuator_forcerange[:] = strength[:, None] * self._force0
        self._limits.write(f, self.faults_cfg)
        return strength

    def observe(self, cmd: torch.Tensor, last_action: torch.Tensor, step: int = 0) -> torch.Tensor:
        """o_t at policy step ``step`` of the trial (encoder faults read as :meth:`FaultState.corrupt` says)."""
        d = self.data
        q = torch.as_tensor(d.qpos, dtype=torch.float32)
        qd = torch.as_tensor(d.qvel, dtype=torch.float32)
        # projected gravity in numpy float32: the arithmetic of a deployment (ftnet.deploy.runtime), bit for bit
        g = torch.from_numpy(quat_rotate_inverse(q[None, 3:7].numpy(), self._gravity_np))[0]
        contact = torch.as_tensor(d.sensordata[self._foot_adr] > self.obs_cfg.contact_threshold)
        o = compose_policy_obs(self.obs_cfg, qd[3:6], g, cmd, q[7:19], qd[6:18], last_action, contact,
                               self.default, self.command_scale)
        if self.faults.encoder_faults:
            o = self.faults.corrupt(o.unsqueeze(0), torch.tensor([step]), self._joint_angles(), self.default,
                                    self.obs_cfg.dof_pos_scale, self.generator)[0]
        return torch.clamp(o, -self.obs_cfg.clip, self.obs_cfg.clip)

    def run(self, seconds: float, cmd: tuple[float, float, float], faults: list[FaultSpec],
            start: mujoco.MjData | None = None) -> list[dict]:
        """One trial under ``faults`` (kept for the next trials until others are given), from the standing pose
        with joint noise, or from a copy of ``start`` (another simulation of this robot mid-run: its state, the
        solver's warm start and the sensors as its last step left them); a record per policy step."""
        m, d = self.model, self.data
        self.faults.set_scripted(faults)
        self.faults.restart(torch.ones(1, dtype=torch.bool))  # a new trial: every fault starts at its onset
        if start is None:
            mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
            d.qpos[7:19] += self.rng.uniform(-0.05, 0.05, 12)
            mujoco.mj_forward(m, d)
        else:
            mujoco.mj_copyData(d, m, start)
        cmd_t = torch.tensor(cmd, dtype=torch.float32)
        action = torch.zeros(12)
        history = None
        latent = None
        records = []
        tilt_limit = self.cfg.termination.max_tilt
        with torch.inference_mode():
            for k in range(int(round(seconds / self.dt))):  # round: 8.34 s / 0.02 s is 416.99999...
                strength = self.apply_faults(k)
                o = self.observe(cmd_t, action, k)
                if history is None:
                    history = o.expand(self.history_length, -1).clone()
                if latent is None or k % self.adaptor_every == 0:
                    latent = self.adaptor(history.unsqueeze(0))
                action = self.actor(o.unsqueeze(0), latent)[0]
                history = torch.cat([o.unsqueeze(0), history[:-1]])  # o_t becomes o_{t-1} for the next step
                d.ctrl[:] = (self.default + self.cfg.action_scale * action).numpy()
                for _ in range(self.decimation):
                    mujoco.mj_step(m, d)
                quat = torch.as_tensor(d.qpos[None, 3:7], dtype=torch.float32)
                up = float(-quat_rotate_inverse(quat, self._gravity)[0, 2])
                yaw = float(quat_yaw(quat)[0])
                vx = math.cos(yaw) * d.qvel[0] + math.sin(yaw) * d.qvel[1]  # forward speed, heading frame
                body = bool(np.any(d.sensordata[self._trunk_adr] > self.cfg.termination.body_contact_force))
                records.append({"t": (k + 1) * self.dt, "height": float(d.qpos[2] - self.ground(d.qpos[:2])),
                                "up": float(up), "vx": vx, "fell": up < math.cos(tilt_limit), "trunk_contact": body,
                                "alpha": strength.tolist(), "joint_pos": d.qpos[7:19].tolist(), "obs": o.tolist()})
                if records[-1]["fell"]:
                    break
        return records


def upright(r: dict, cfg: EvalCfg) -> bool:
    """The evaluation's criteria for one record: the trunk at least ``min_height`` above the ground, tilted at most
    ``max_tilt``, and not lying on it (trunk or head touching)."""
    return r["height"] >= cfg.min_height and r["up"] >= math.cos(cfg.max_tilt) and not r.get("trunk_contact", False)


def trial_outcome(records: list[dict], cfg: EvalCfg, walk_s: float) -> tuple[bool, float]:
    """(recovered, mean forward speed after the recovery window) with the criteria of ftnet.evaluation.protocols:
    upright within the window, no fall, and upright at every step after it until the trial's end."""
    onset, end = cfg.onset_s, cfg.onset_s + cfg.recovery_s
    fell = any(r["fell"] for r in records)
    got_up = any(upright(r, cfg) for r in records if onset <= r["t"] <= end + 1e-9)
    stayed_up = all(upright(r, cfg) for r in records if r["t"] > end + 1e-9)
    after = [r["vx"] for r in records if r["t"] > end]
    complete = records and records[-1]["t"] >= end + walk_s - 1e-6
    recovered = bool(got_up and not fell and complete and stayed_up)
    return recovered, (sum(after) / len(after) if after else 0.0)


def run_fell(records: list[dict], cfg: EvalCfg) -> bool:
    """A single run fell: the tilt termination, or not upright (:func:`upright`) for longer than the recovery window
    (a failure may put it down for that long) or at its end."""
    down, longest = 0.0, 0.0
    dt = records[1]["t"] - records[0]["t"] if len(records) > 1 else 0.02
    for r in records:
        down = down + dt if not upright(r, cfg) else 0.0
        longest = max(longest, down)
    return bool(records and (any(r["fell"] for r in records) or longest > cfg.recovery_s
                             or not upright(records[-1], cfg)))


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--export", required=True, help="directory written by play.py --export")
    p.add_argument("--task", default="go1_ft")
    p.add_argument("--cmd", default="0.35,0,0")
    p.add_argument("--fault", action="append", default=[], metavar="TARGET[:enc]=VALUE[@SECONDS]",
                   help=f"a fault of the single run, repeatable: {FAULT_SYNTAX}")
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--adaptor_every", type=int, default=1, help="refresh e_phi every k policy steps")
    p.add_argument("--trials", type=int, default=0, help="SsR and FTL over this many trials each (0: one run)")
    p.add_argument("--trial_fault", default="LEG_calf=0.0", metavar="TEMPLATE",
                   help="--trials: the fault of each trial, LEG replaced by FR, FL, RR, RL in turn, without @SECONDS "
                        "(the protocol's onset), e.g. LEG_calf=lock, LEG_leg=0.0, LEG_calf:enc=stuck")
    p.add_argument("--onset_spread_s", type=float, default=0.0,
                   help="--trials: spread each leg's onsets over this many seconds, as python -m ftnet.eval does")
    p.add_argument("--terrain", default="flat", choices=("task", *get_args(TerrainKind)),
                   help="the ground: flat (default, as ftnet.evaluation.table2's protocols), task (the task's training ground), "
                        "or a kind of ftnet.envs.terrain (undulating, slope, cobble, steps)")
    p.add_argument("--model", default="ftnet", choices=tuple(MODEL_VARIANTS),
                   help="the robot's physics: " + "; ".join(f"{k}: {v}" for k, v in MODEL_VARIANTS.items()))
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    task = cli.resolve_task(args.task)
    if args.terrain != "task":
        task = dataclasses.replace(task, env=dataclasses.replace(
            task.env, terrain=dataclasses.replace(task.env.terrain, kind=args.terrain)))
    cmd = cli.parse_cmd(args.cmd)
    try:
        faults = parse_faults(args.fault)
    except ValueError as e:
        cli.fail(f"--fault: {e}")
    if "LEG" not in args.trial_fault or "@" in args.trial_fault:
        cli.fail(f"--trial_fault must name LEG and no onset, e.g. LEG_calf=lock, got {args.trial_fault!r}")
    try:
        trial_faults = {leg: parse_faults([args.trial_fault.replace("LEG", leg)]) for leg in go1.LEGS}
    except ValueError as e:
        cli.fail(f"--trial_fault: {e}")
    if not (Path(args.export) / "adaptor.pt").is_file():
        cli.fail(f"{args.export} has no adaptor.pt / actor.pt: write them with play.py --export DIR")
    torch.set_num_threads(1)
    runner = Sim2Sim(args.export, task, args.adaptor_every, model=args.model)
    out: dict = {"task": task.name, "export": str(args.export), "adaptor_every": args.adaptor_every,
                 "terrain": task.env.terrain.kind, "model": args.model}
    if args.trials > 0:
        cfg = EvalCfg(onset_spread_s=args.onset_spread_s)
        ssr, walk = [], []
        onsets = onset_steps(args.trials, cfg.onset_s, cfg.onset_spread_s, runner.dt).tolist()
        progress = cli.Progress(args.trials, "sim-to-sim trials")
        for i in range(args.trials):
            onset_s = onsets[i] * runner.dt
            trial = dataclasses.replace(cfg, onset_s=onset_s)
            spec = [dataclasses.replace(f, onset_s=onset_s) for f in trial_faults[go1.LEGS[i % 4]]]
            rec = runner.run(onset_s + cfg.recovery_s + cfg.hold_s, (0.0, 0.0, 0.0), spec)
            ssr.append(trial_outcome(rec, trial, cfg.hold_s)[0])
            rec = runner.run(onset_s + cfg.recovery_s + cfg.walk_s, (cfg.speed, 0.0, 0.0), spec)
            walk.append(trial_outcome(rec, trial, cfg.walk_s))
            progress.done(f"{go1.LEGS[i % 4]} trial {i + 1}")
        progress.close()
        ssr = torch.tensor(ssr, dtype=torch.bool)
        ftl = fault_tolerant({"recovered": torch.tensor([ok for ok, _ in walk], dtype=torch.bool),
                              "mean_speed": torch.tensor([speed for _, speed in walk])}, cfg)
        (ssr_rate, ssr_ci), (ftl_rate, ftl_ci) = rate_with_interval(ssr), rate_with_interval(ftl)
        out.update(SsR=ssr_rate, SsR_ci95=ssr_ci, FTL=ftl_rate, FTL_ci95=ftl_ci, trials=args.trials,
                   trial_fault=args.trial_fault, onset_spread_s=args.onset_spread_s,
                   FTL_vx_after=sum(speed for _, speed in walk) / len(walk))
        out["per_leg"] = {"SsR": per_leg(ssr), "FTL": per_leg(ftl)}
    else:
        rec = runner.run(args.seconds, cmd, faults)
        out.update(records=rec, fell=run_fell(rec, EvalCfg()),
                   mean_vx=sum(r["vx"] for r in rec) / max(1, len(rec)))
    print(json.dumps({k: v for k, v in out.items() if k != "records"}))
    if args.json:
        Path(args.json).write_text(json.dumps(out))
        print(f"[ftnet] wrote {args.json}")
    return out


if __name__ == "__main__":
    main()
