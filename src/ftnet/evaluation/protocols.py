"""Evaluation protocols of Table II (Sec. IV-E) in simulation: FD, SsR, DynR and FTL.

Every protocol runs its trials as parallel worlds of one env, with per-world scripted faults, a nominal robot
(no rigid-body randomisation, no observation noise), flat ground unless a terrain is given, and the start pose
fixed (heading along world x, small joint noise so trials differ). The failure is on a calf joint, the joint the
paper's experiments break (Figs. 6, 7); trials cycle over the four legs.

* FD, final deviation [m]: partial failure alpha (0.3 and 0.1) from t = 0, command v_x = ``speed``; when the
  robot has advanced ``distance`` (4 m) along world x (its initial local x axis), FD is its distance from the
  world x axis, |y|. A trial that never gets there is measured at the end of its horizon; a fall ends the trial
  where it happened (falls are counted). Mean over trials (5 per leg). The yaw-rate command is 0 (the paper's
  "along its local x-axis"); with ``heading_gain`` > 0 an operator holds the heading along world x instead,
  omega_z = clip(heading_gain * wrap(0 - yaw), -1, 1) (legged_gym's heading command), a diagnostic that separates
  a policy that turns under the fault from one that drifts sideways. Per trial also the heading when it ends
  and its mean yaw rate (``yaw_end_per_trial``, ``yaw_rate_per_trial``, ``mean_abs_yaw_rate``).
* SsR, stand-still recovery success rate [%]: standing (zero command), complete failure (alpha = 0) at
  ``onset_s``. Success: within ``recovery_s`` of the onset the trunk is upright again (height above the ground
  >= ``min_height`` and tilt <= ``max_tilt``), no fall until the end of the trial, and upright at every step of
  the ``hold_s`` after the recovery window.
  Caveat, measured on the CPU (2026-12-14) with a 2-iteration go1_ft_drparam policy: it scored SsR 100 %. With
  constraint C the limp calf stops at L = 2.1 rad and the joint limit carries the load, so a standing robot
  sags (trunk about 0.27 m) instead of collapsing, and these thresholds call that upright. On such a robot SsR
  measures "does not fall"; the thresholds (``min_height``, ``max_tilt``) are the place to make it stricter.
* DynR, dynamic recovery success rate [%]: the same while walking at ``speed``.
* FTL, fault-tolerant locomotion success rate [%]: a DynR trial that, after recovering, walks ``walk_s`` (10 s)
  without falling at a mean forward speed of at least ``speed_share`` (50 %) of the command.
* gait: the healthy robot at ``speed``, no fault: duty factor and load per foot, feet in use, yaw rate
  (:func:`healthy_gait`; the paper's policy walks on four feet until a motor fails).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import torch

from ftnet import go1
from ftnet.envs.faults import NEVER
from ftnet.envs.math import heading_command, quat_yaw

CALVES = tuple(go1.JOINT_NAMES.index(f"{leg}_calf") for leg in go1.LEGS)


@dataclass(frozen=True, kw_only=True)
class EvalCfg:
    """Protocol settings (defaults: the paper's where it gives them)."""

    speed: float = 0.35
    """Forward command (m/s), the paper's dynamic tests."""
    distance: float = 4.0
    """FD: distance walked along the initial heading (m)."""
    fd_alphas: tuple[float, ...] = (0.3, 0.1)
    fd_trials_per_leg: int = 5
    fd_timeout_s: float = 30.0
    heading_gain: float = 0.0
    """FD: 0 commands yaw rate 0; > 0 holds the heading along world x (yaw-rate command proportional to the heading
    error, clipped to the trained range +-1 rad/s)."""
    ssr_trials: int = 64
    """Stand-still trials (16 per leg)."""
    dyn_trials: int = 64
    onset_s: float = 2.0
    """Failure onset in the recovery trials (s)."""
    onset_spread_s: float = 0.0
    """Recovery trials: the onsets of a leg's trials spread evenly over [onset_s, onset_s + onset_spread_s], so
    they meet the gait at different phases (0: every trial at onset_s; ~0.5 s covers a gait cycle)."""
    recovery_s: float = 3.0
    """Time allowed to be upright again after the onset (s)."""
    hold_s: float = 3.0
    """SsR: time after the recovery window the robot must stay up (s)."""
    walk_s: float = 10.0
    """FTL: walking time after the recovery window (s)."""
    speed_share: float = 0.5
    min_height: float = 0.18
    """Upright: trunk height above the ground (m) at least this..."""
    max_tilt: float = 0.6
    """...and tilt from vertical (rad) at most this."""
    joint_noise: float = 0.05
    gait_worlds: int = 8
    """Healthy gait (:func:`healthy_gait`): robots walking at ``speed``..."""
    gait_steps: int = 500
    """...for this many policy steps, the first 100 left out."""
    seed: int = 0


def make_eval_env(task, num_envs: int, device: str, cfg: EvalCfg, terrain=None):
    """An env of ``task`` for evaluation: nominal robot, no noise, fixed start, scripted faults."""
    from ftnet.envs.env import Go1Env

    env_cfg = task.env
    env_cfg = dataclasses.replace(
        env_cfg,
        num_envs=num_envs,
        seed=cfg.seed,
        observations=dataclasses.replace(env_cfg.observations, add_noise=False),
        init=dataclasses.replace(env_cfg.init, yaw_range=0.0, base_lin_vel=0.0, base_ang_vel=0.0,
                                 joint_pos_noise=cfg.joint_noise),
        terrain=terrain if terrain is not None else dataclasses.replace(env_cfg.terrain, kind="flat"),
        faults=dataclasses.replace(env_cfg.faults, enabled=True),
        domain_rand=dataclasses.replace(env_cfg.domain_rand, enabled=False),
        termination=dataclasses.replace(env_cfg.termination, episode_length_s=1e6),
    )
    return Go1Env(env_cfg, device)


def onset_steps(num_envs: int, onset_s: float, spread_s: float, dt: float, legs: int = 4) -> torch.Tensor:
    """Onset step per world: trial j of each leg (worlds 4j .. 4j + 3; ``legs`` = 1: world j) at
    onset_s + spread_s * j / (m - 1), m the trials per leg."""
    m = (num_envs + legs - 1) // legs
    j = torch.arange(num_envs) // legs
    t = onset_s + spread_s * j.double() / max(1, m - 1)
    return torch.round(t / dt).long()


def _script_calf_faults(env, alpha: float, onset_s: float, spread_s: float = 0.0) -> torch.Tensor:
    """World k gets alpha on the calf of leg k % 4 from its onset on (:func:`onset_steps`); returns the onset step
    per world."""
    n = env.num_envs
    joints = torch.tensor([CALVES[k % 4] for k in range(n)], device=env.device)
    a = torch.ones(n, 12, device=env.device)
    onset = torch.full((n, 12), NEVER, dtype=torch.long, device=env.device)
    steps = onset_steps(n, onset_s, spread_s, env.dt).to(env.device)
    a[torch.arange(n), joints] = alpha
    onset[torch.arange(n), joints] = steps
    env.faults.set_scripted_per_world(a, onset)
    return steps


def start_trials(env, cmd: tuple[float, float, float]) -> None:
    """Reset every world to the fixed start, fix the command, and put the scripted faults in force."""
    env.reset(torch.ones(env.num_envs, dtype=torch.bool, device=env.device))
    env.set_commands(cmd)
    env._apply_faults()
    env._compute_observations()


def final_deviation(env, policy, alpha: float, cfg: EvalCfg) -> dict:
    """FD for partial failure ``alpha``: one trial per world (env.num_envs = 4 legs x trials per leg)."""
    _script_calf_faults(env, alpha, 0.0)
    start_trials(env, (cfg.speed, 0.0, 0.0))
    n = env.num_envs
    done = torch.zeros(n, dtype=torch.bool, device=env.device)
    fell = torch.zeros_like(done)
    fd = torch.zeros(n, device=env.device)
    yaw_end = torch.zeros(n, device=env.device)  # heading when the trial ends (rad)
    wz_sum = torch.zeros(n, device=env.device)  # yaw rate summed over the trial's steps
    n_steps = torch.zeros(n, device=env.device)
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(int(cfg.fd_timeout_s / env.dt)):
            y_before = env.base_pos[:, 1].clone()
            if cfg.heading_gain > 0.0:  # seen by the policy from the next observation on
                wz = heading_command(quat_yaw(env.base_quat), cfg.heading_gain)
                env.set_commands(torch.stack([torch.full_like(wz, cfg.speed), torch.zeros_like(wz), wz], dim=-1))
            obs, _, dones, extras = env.step(policy(obs))
            terminated = dones & ~extras["time_outs"]
            arrived = (env.base_pos[:, 0] >= cfg.distance) & ~terminated
            fd = torch.where(~done & arrived, env.base_pos[:, 1].abs(), fd)
            fd = torch.where(~done & terminated, y_before.abs(), fd)
            fell |= ~done & terminated
            wz_sum += torch.where(done, 0.0, env.base_ang_vel[:, 2])
            n_steps += (~done).float()
            yaw_end = torch.where(~done & (arrived | terminated), quat_yaw(env.base_quat), yaw_end)
            done |= arrived | terminated
            if bool(done.all()):
                break
        fd = torch.where(done, fd, env.base_pos[:, 1].abs())
        yaw_end = torch.where(done, yaw_end, quat_yaw(env.base_quat))
    yaw_rate = wz_sum / n_steps.clamp(min=1.0)
    return {"alpha": alpha, "FD": fd.mean().item(), "per_trial": fd.tolist(), "falls": int(fell.sum()),
            "arrived": int((done & ~fell).sum()), "yaw_end_per_trial": yaw_end.tolist(),
            "mean_abs_yaw_rate": yaw_rate.abs().mean().item(), "yaw_rate_per_trial": yaw_rate.tolist()}


def recovery_trials(env, policy, cmd: tuple[float, float, float], cfg: EvalCfg, walk_s: float,
                    observe=None, onset: torch.Tensor | None = None) -> dict:
    """Complete calf failure (alpha = 0) at ``onset_s`` (:func:`_script_calf_faults`), or, given ``onset`` (N,),
    the faults scripted in ``env`` (per world, e.g. :meth:`ftnet.envs.faults.FaultState.set_scripted_worlds`) with
    their onset steps; per world: recovered (upright within ``recovery_s`` of the onset, never fell, and upright at
    every step after the recovery window) and, over the ``walk_s`` after the recovery window, the mean forward
    speed. Returns also ``onset`` and ``window_end`` (steps, per world).
    ``observe(k, obs, fell)``, if given, is called after step k with the observation that chose its action and
    which worlds have fallen so far (e.g. to trace the latents through the trials)."""
    if onset is None:
        onset = _script_calf_faults(env, 0.0, cfg.onset_s, cfg.onset_spread_s)
    start_trials(env, cmd)
    n, dt = env.num_envs, env.dt
    window_end = onset + int(cfg.recovery_s / dt)
    walk_end = window_end + int(walk_s / dt)
    total = int(walk_end.max())
    got_up = torch.zeros(n, dtype=torch.bool, device=env.device)
    fell = torch.zeros_like(got_up)
    stayed_up = torch.ones_like(got_up)
    dist = torch.zeros(n, device=env.device)
    contact_after = torch.zeros(n, 4, device=env.device)  # steps with each foot down over the walk
    force_after = torch.zeros_like(contact_after)  # each foot's normal force summed over the walk (N)
    obs = env.get_observations()
    cos_tilt = math.cos(cfg.max_tilt)
    with torch.inference_mode():
        for k in range(1, total + 1):
            chose = obs
            obs, _, dones, extras = env.step(policy(obs))
            fell |= dones & ~extras["time_outs"] & (k <= walk_end)  # a world's trial ends at its walk_end
            if observe is not None:
                observe(k, chose, fell)
            upright = (env.base_height >= cfg.min_height) & (-env.projected_gravity[:, 2] >= cos_tilt)
            in_window = (onset <= k) & (k <= window_end)
            got_up |= in_window & upright & ~fell
            after = (k > window_end) & (k <= walk_end)
            dist += torch.where(after, env.base_lin_vel[:, 0] * dt, 0.0)
            contact_after += env.foot_contact.float() * after.unsqueeze(-1)
            force_after += env.foot_force * after.unsqueeze(-1)
            stayed_up &= upright | ~after
    recovered = got_up & ~fell & stayed_up
    speed = dist / max(walk_s, dt)
    walk_steps = max(int(walk_s / dt), 1)
    return {"recovered": recovered, "mean_speed": speed, "fell": fell, "onset": onset, "window_end": window_end,
            "duty_after": contact_after / walk_steps, "load_after": force_after / walk_steps}


def gait_after_failure(dyn: dict) -> dict:
    """How the robots that recovered walk on after a complete calf failure (world k: leg k % 4,
    :func:`_script_calf_faults`), over the ``walk_s`` after the recovery window (``dyn``: :func:`recovery_trials`'
    result). ``three_feet`` [%]: the share of the recovered trials walking on the three intact feet
    (:func:`ftnet.envs.gait.on_three_feet`), with its counts ``three_feet_trials`` and ``recovered_trials``;
    ``failed_foot_duty``: the failed foot's mean duty factor over them, ``failed_foot_load``: the share of the
    robot's weight on the ground it carries (its mean normal force over all four's, where ``dyn`` has
    ``load_after``): a foot dragged along on a limp calf touches the ground without carrying the robot;
    ``speed_on_three`` and ``speed_otherwise`` [m/s] (where ``dyn`` has ``mean_speed``): the mean forward speed after
    the window of the recovered trials on three feet and of the other recovered ones (None where there are none),
    what walking on three feet costs in speed (FTL's line is half the command); ``per_leg``: the same by failed leg,
    with each foot's mean duty factor (``duty``; None where no trial of that leg recovered)."""
    from ftnet.envs.gait import on_three_feet

    rec, duty = dyn["recovered"], dyn["duty_after"]
    failed = torch.arange(rec.shape[0], device=rec.device) % 4
    three = on_three_feet(duty, failed) & rec
    own = duty.gather(1, failed.unsqueeze(1)).squeeze(1)
    load = dyn.get("load_after")
    share = (load.gather(1, failed.unsqueeze(1)).squeeze(1) / load.sum(1).clamp(min=1e-6)) if load is not None else None
    speed = dyn.get("mean_speed")

    def summary(mask) -> dict:
        n = int(mask.sum())
        out = {"recovered_trials": n, "three_feet_trials": int(three[mask].sum()),
               "three_feet": 100.0 * int(three[mask].sum()) / n if n else None,
               "failed_foot_duty": own[mask].mean().item() if n else None}
        if share is not None:
            out["failed_foot_load"] = share[mask].mean().item() if n else None
        if speed is not None:
            for key, which in (("speed_on_three", mask & three), ("speed_otherwise", mask & ~three)):
                out[key] = speed[which].mean().item() if bool(which.any()) else None
        return out

    out = summary(rec)
    out["per_leg"] = {}
    for k, leg in enumerate(go1.LEGS):
        mask = rec & (failed == k)
        out["per_leg"][leg] = {**summary(mask), "duty": dict(zip(go1.LEGS, duty[mask].mean(0).tolist()))
                               if bool(mask.any()) else None}
    return out


def _after_failure_over_seeds(rows: list[dict]) -> dict:
    """:func:`gait_after_failure` over seeds: the trials pooled (counts summed, duty factors, load shares and speeds
    weighted by them; the load share and the speeds only where every seed has them)."""
    def pool(parts: list[dict]) -> dict:
        n = sum(p["recovered_trials"] for p in parts)
        k = sum(p["three_feet_trials"] for p in parts)

        def weighted(key, count=lambda p: p["recovered_trials"]):
            """``key``'s mean over the seeds, each weighted by its ``count`` of trials; None where there are none."""
            m = sum(count(p) for p in parts)
            return sum(p[key] * count(p) for p in parts if count(p)) / m if m else None

        out = {"recovered_trials": n, "three_feet_trials": k, "three_feet": 100.0 * k / n if n else None,
               "failed_foot_duty": weighted("failed_foot_duty")}
        if all("failed_foot_load" in p for p in parts):
            out["failed_foot_load"] = weighted("failed_foot_load")
        if all("speed_on_three" in p for p in parts):
            out["speed_on_three"] = weighted("speed_on_three", lambda p: p["three_feet_trials"])
            out["speed_otherwise"] = weighted("speed_otherwise", lambda p: p["recovered_trials"] - p["three_feet_trials"])
        return out

    out = pool(rows)
    out["per_leg"] = {}
    for leg in go1.LEGS:
        parts = [r["per_leg"][leg] for r in rows]
        n = sum(p["recovered_trials"] for p in parts)
        duty = ({f: sum(p["duty"][f] * p["recovered_trials"] for p in parts if p["duty"]) / n for f in go1.LEGS}
                if n else None)
        out["per_leg"][leg] = {**pool(parts), "duty": duty}
    return out


def healthy_gait(env, policy, cfg: EvalCfg, steps: int = 500, skip: int = 100) -> dict:
    """The healthy gait at the walking command (``speed``, 0, 0): no fault, every world from the start pose; the
    first ``skip`` policy steps (2 s) are left out. Per foot (:data:`ftnet.go1.LEGS`): the duty factor (share of
    steps in contact, mean over the worlds), the mean normal load (N) and the mean height of the sphere's lowest
    point (m), the mean position of its contact point relative to the COM's projection while loaded (m, heading
    frame x forward, y left; :func:`ftnet.envs.gait.foot_offsets`); ``feet_in_use``, how many feet have a duty factor
    of at least :class:`ftnet.envs.gait.GaitCfg`'s ``min_duty`` (0.25), with ``feet_in_use_per_world``; the mean
    forward speed and yaw rate (rad/s), each term of the env's reward per second (w_i r_i), and the gait pattern:
    ``airborne_share``, ``in_phase_share``, ``diagonal_share`` (over all worlds' steps), ``walks`` (the mean forward
    speed at least a quarter of the command) and ``natural`` (it walks, airborne under 5 %, in phase at most 20 %).
    Definitions: :mod:`ftnet.envs.gait`."""
    from ftnet.envs.gait import PATTERNS, GaitCfg, feet_in_use, foot_offsets, is_natural, pattern_flags

    if env.faults is not None:
        env.set_faults([])
    start_trials(env, (cfg.speed, 0.0, 0.0))
    rm = env.reward_manager
    contact = torch.zeros(env.num_envs, 4, device=env.device)
    force = torch.zeros_like(contact)
    foot_z = torch.zeros_like(contact)
    offset = torch.zeros(env.num_envs, 4, 2, device=env.device)
    pattern = torch.zeros(len(PATTERNS), device=env.device)
    vx = torch.zeros(env.num_envs, device=env.device)
    wz = torch.zeros_like(vx)
    obs = env.get_observations()
    with torch.inference_mode():
        for k in range(steps):
            obs, _, _, _ = env.step(policy(obs))
            if k == skip - 1:
                rm.episode_sums.zero_()
            if k >= skip:
                contact += env.foot_contact.float()
                force += env.foot_force
                foot_z += env.foot_pos[:, :, 2]
                offset += foot_offsets(env.foot_pos, env.com, env.base_quat) * env.foot_contact.unsqueeze(-1)
                pattern += pattern_flags(env.foot_contact).sum(0)
                vx += env.base_lin_vel[:, 0]
                wz += env.base_ang_vel[:, 2]
    n = max(steps - skip, 1)
    duty = contact / n
    gcfg = GaitCfg()
    min_duty = gcfg.min_duty
    mean_vx = (vx / n).mean().item()
    walks = mean_vx >= gcfg.min_speed_share * cfg.speed
    legs = lambda x: dict(zip(go1.LEGS, x.mean(0).tolist()))  # noqa: E731
    shares = dict(zip((f"{k}_share" for k in PATTERNS), (pattern / (n * env.num_envs)).tolist()))
    return {"cmd": [cfg.speed, 0.0, 0.0], "worlds": env.num_envs, "steps": steps, "skip": skip,
            "duty": legs(duty), "load_n": legs(force / n), "foot_height_m": legs(foot_z / n),
            "foot_offset_m": {leg: [round(v, 4) for v in xy] for leg, xy in
                              zip(go1.LEGS, (offset.sum(0) / contact.sum(0).clamp(min=1.0).unsqueeze(-1)).tolist())},
            "feet_in_use": int(feet_in_use(duty.mean(0), min_duty)),
            "feet_in_use_per_world": feet_in_use(duty, min_duty).tolist(),
            **shares, "walks": walks,
            "natural": walks and bool(is_natural(shares["airborne_share"], shares["in_phase_share"], gcfg)),
            "mean_vx": mean_vx, "yaw_rate": (wz / n).mean().item(),
            "reward_per_s": dict(zip(rm.names, (rm.episode_sums.mean(0) / (n * env.dt)).tolist()))}


def _no_tick(label: str) -> None:
    """What a protocol calls after each block when nobody follows its progress."""


def recovery_rates(task, policy_factory, device: str, cfg: EvalCfg = EvalCfg(), tick=_no_tick) -> dict:
    """SsR, DynR and FTL [%] of one policy, each with its 95 % Wilson interval (``<rate>_ci95``) and ``per_leg``
    (by the leg whose calf failed), DynR's mean speed after the recovery window and how its recovered robots walk
    on (``after_failure``, :func:`gait_after_failure`). ``tick(label)`` after each of its two blocks of trials (a
    command's :class:`ftnet.cli.Progress`)."""
    out: dict = {}
    env = make_eval_env(task, cfg.ssr_trials, device, cfg)
    ssr = recovery_trials(env, policy_factory(env), (0.0, 0.0, 0.0), cfg, cfg.hold_s)
    out["SsR"], out["SsR_ci95"] = rate_with_interval(ssr["recovered"])
    tick("SsR")
    env = make_eval_env(task, cfg.dyn_trials, device, cfg)
    dyn = recovery_trials(env, policy_factory(env), (cfg.speed, 0.0, 0.0), cfg, cfg.walk_s)
    out["DynR"], out["DynR_ci95"] = rate_with_interval(dyn["recovered"])
    tick("DynR, FTL")
    ftl = fault_tolerant(dyn, cfg)
    out["FTL"], out["FTL_ci95"] = rate_with_interval(ftl)
    out["DynR_mean_speed_after"] = dyn["mean_speed"].mean().item()
    out["per_leg"] = {"SsR": per_leg(ssr["recovered"]), "DynR": per_leg(dyn["recovered"]), "FTL": per_leg(ftl)}
    out["after_failure"] = gait_after_failure(dyn)
    return out


def evaluate(task, policy_factory, device: str, cfg: EvalCfg = EvalCfg(), tick=_no_tick) -> dict:
    """All Table II metrics for one policy. ``policy_factory(env)`` returns the policy for an env; ``tick(label)``
    after each of its ``evaluate_blocks(cfg)`` blocks."""
    out: dict = {}
    env = make_eval_env(task, 4 * cfg.fd_trials_per_leg, device, cfg)
    policy = policy_factory(env)
    for alpha in cfg.fd_alphas:
        r = final_deviation(env, policy, alpha, cfg)
        out[f"FD_{alpha}"] = r["FD"]
        out[f"FD_{alpha}_detail"] = r
        tick(f"FD {alpha}")
    out.update(recovery_rates(task, policy_factory, device, cfg, tick))
    env = make_eval_env(task, cfg.gait_worlds, device, cfg)
    out["gait"] = healthy_gait(env, policy_factory(env), cfg, cfg.gait_steps, skip=min(100, cfg.gait_steps // 2))
    tick("healthy gait")
    return out


def evaluate_blocks(cfg: EvalCfg) -> int:
    """How many times :func:`evaluate` ticks: FD per alpha, SsR, DynR, the gait."""
    return len(cfg.fd_alphas) + 3


def fault_tolerant(dyn: dict, cfg: EvalCfg) -> torch.Tensor:
    """FTL's success per walking trial: recovered, then a mean forward speed of at least ``speed_share`` of the
    command."""
    return dyn["recovered"] & (dyn["mean_speed"] >= cfg.speed_share * cfg.speed)


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval [%] of a success rate, ``z`` = 1.96 for 95 %: with p = k / n,

        (p + z^2 / 2n  -/+  z sqrt(p (1 - p) / n + z^2 / 4n^2)) / (1 + z^2 / n).

    It stays inside [0, 100] and is not empty at 0 or n successes, where the normal approximation fails: 64 of 64
    trials give [94.3, 100], so a measured 100 % does not tell SsR >= 95 % apart from 94 %."""
    if trials <= 0:
        return (0.0, 100.0)
    p = successes / trials
    centre = p + z * z / (2 * trials)
    half = z * math.sqrt(p * (1.0 - p) / trials + z * z / (4 * trials * trials))
    scale = 1.0 + z * z / trials
    return (100.0 * max(0.0, (centre - half) / scale), 100.0 * min(1.0, (centre + half) / scale))


def rate_with_interval(success: torch.Tensor) -> tuple[float, list[float]]:
    """Success rate [%] of a boolean trial vector and its 95 % Wilson interval."""
    k, n = int(success.sum().item()), success.numel()
    return 100.0 * k / max(n, 1), list(wilson_interval(k, n))


def leg_means(values: torch.Tensor) -> dict[str, float]:
    """Mean of a per-trial value per failed leg: world k broke the calf of leg k % 4 (go1.LEGS order)."""
    return {leg: values[k::4].float().mean().item() for k, leg in enumerate(go1.LEGS)}


def per_leg(success: torch.Tensor) -> dict[str, float]:
    """Success rate [%] per failed leg (:func:`leg_means` of the success flags)."""
    return {leg: 100.0 * mean for leg, mean in leg_means(success).items()}


EVAL_TERRAINS = ("slope", "cobble", "steps")
"""Fig. 8's robustness terrains (Sec. IV-D), generated by :mod:`ftnet.envs.terrain` with its default sizes."""


def terrain_success(task, policy_factory, device: str, cfg: EvalCfg = EvalCfg(),
                    kinds: tuple[str, ...] = EVAL_TERRAINS, tick=_no_tick) -> dict:
    """Fig. 8: DynR and FTL success rates [%] of the walking trials (complete calf failure at ``onset_s``) on
    each evaluation terrain, robots spread over it; ``tick(kind)`` after each terrain."""
    from ftnet.config import TerrainCfg

    out = {}
    for kind in kinds:
        terrain = dataclasses.replace(task.env.terrain, kind=kind) if task.env.terrain.kind != "flat" else \
            TerrainCfg(kind=kind)
        env = make_eval_env(task, cfg.dyn_trials, device, cfg, terrain=terrain)
        dyn = recovery_trials(env, policy_factory(env), (cfg.speed, 0.0, 0.0), cfg, cfg.walk_s)
        (dynr, dynr_ci), (ftl_rate, ftl_ci) = rate_with_interval(dyn["recovered"]), rate_with_interval(
            fault_tolerant(dyn, cfg))
        out[kind] = {"DynR": dynr, "FTL": ftl_rate, "DynR_ci95": dynr_ci, "FTL_ci95": ftl_ci}
        tick(kind)
    return out


RATE_TRIALS = {"SsR": "ssr_trials", "DynR": "dyn_trials", "FTL": "dyn_trials"}
"""Each rate and the EvalCfg field that gives its number of trials."""


def pooled_rate(rates: list[float], trials: int) -> tuple[float, list[float]]:
    """The mean [%] of several seeds' rates, each over ``trials`` trials, and the 95 % Wilson interval of all their
    trials pooled (seeds x trials): how well the mean is measured, not how far the seeds lie apart."""
    successes = round(sum(r * trials / 100.0 for r in rates))
    return sum(rates) / len(rates), list(wilson_interval(successes, trials * len(rates)))


def _min_max(values) -> list[float]:
    values = list(values)
    return [min(values), max(values)]


def _rates_over_seeds(rows: list[dict], cfg: EvalCfg) -> dict:
    """SsR / DynR / FTL (pooled intervals) and per_leg means over seeds' :func:`recovery_rates` results."""
    out: dict = {}
    for key, field in RATE_TRIALS.items():
        out[key], out[f"{key}_ci95"] = pooled_rate([r[key] for r in rows], getattr(cfg, field))
    out["per_leg"] = {proto: {leg: sum(r["per_leg"][proto][leg] for r in rows) / len(rows) for leg in go1.LEGS}
                      for proto in rows[0]["per_leg"]}
    if all("after_failure" in r for r in rows):
        out["after_failure"] = _after_failure_over_seeds([r["after_failure"] for r in rows])
    return out


def _gait_over_seeds(gaits: list[dict]) -> dict:
    """The seeds' healthy gaits in one: the mean duty factor and load of each foot, and, since a mean hides a foot
    that one seed holds up, each foot's lowest duty factor and the fewest feet in use over the seeds; the gait
    pattern's shares as their means, ``<pattern>_share_per_seed``, and ``natural`` only where every seed's is."""
    from ftnet.envs.gait import PATTERNS

    def mean(key, leg=None):
        vals = [g[key] if leg is None else g[key][leg] for g in gaits]
        return sum(vals) / len(vals)

    pattern = {} if any("airborne_share" not in g for g in gaits) else {  # results from before the pattern existed
        **{f"{k}_share": mean(f"{k}_share") for k in PATTERNS},
        **{f"{k}_share_per_seed": [g[f"{k}_share"] for g in gaits] for k in PATTERNS},
        "natural": all(g["natural"] for g in gaits), "walks": all(g.get("walks", True) for g in gaits)}
    return {"feet_in_use": min(g["feet_in_use"] for g in gaits),
            "feet_in_use_per_seed": [g["feet_in_use"] for g in gaits],
            "duty": {leg: mean("duty", leg) for leg in go1.LEGS},
            "duty_min": {leg: min(g["duty"][leg] for g in gaits) for leg in go1.LEGS},
            "load_n": {leg: mean("load_n", leg) for leg in go1.LEGS},
            "foot_offset_m": {leg: [sum(g["foot_offset_m"][leg][a] for g in gaits) / len(gaits) for a in (0, 1)]
                              for leg in go1.LEGS},
            "mean_vx": mean("mean_vx"), "yaw_rate": mean("yaw_rate"), **pattern}


def over_seeds(rows: list[dict], cfg: EvalCfg) -> dict:
    """One variant's row from its seeds' rows (each an :func:`evaluate` result, with ``seed`` and ``checkpoint``,
    optionally ``encoder``: :func:`recovery_rates` with E_theta(mu), and ``terrains``).

    The figures are the means over the seeds (FD, SsR, DynR, FTL, each leg's rates, the gait as
    :func:`_gait_over_seeds`), each rate with the 95 % interval of the pooled trials; ``spread`` holds the min and
    max of each figure over the seeds, ``seeds`` the rows themselves. One seed gives its own figures."""
    out: dict = {f"FD_{a}": sum(r[f"FD_{a}"] for r in rows) / len(rows) for a in cfg.fd_alphas}
    out.update(_rates_over_seeds(rows, cfg))
    out["gait"] = _gait_over_seeds([r["gait"] for r in rows])
    spread: dict = {k: _min_max(r[k] for r in rows) for k in [f"FD_{a}" for a in cfg.fd_alphas] + list(RATE_TRIALS)}
    spread["per_leg"] = {proto: {leg: _min_max(r["per_leg"][proto][leg] for r in rows) for leg in go1.LEGS}
                         for proto in rows[0]["per_leg"]}
    spread["feet_in_use"] = _min_max(r["gait"]["feet_in_use"] for r in rows)
    if all("encoder" in r for r in rows):
        out["encoder"] = _rates_over_seeds([r["encoder"] for r in rows], cfg)
        spread["encoder"] = {k: _min_max(r["encoder"][k] for r in rows) for k in RATE_TRIALS}
    if all("terrains" in r for r in rows):
        out["terrains"] = {}
        for kind in rows[0]["terrains"]:
            t = out["terrains"][kind] = {}
            for key in ("DynR", "FTL"):
                t[key], t[f"{key}_ci95"] = pooled_rate([r["terrains"][kind][key] for r in rows], cfg.dyn_trials)
    out["spread"], out["seeds"] = spread, rows
    return out

