"""Reward terms of the paper's Table I, one function per term, found by name.

Each term ``r_i(env) -> (num_envs,)`` reads the env's state buffers (:class:`ftnet.envs.state.EnvState`).
The weights w_i live in :class:`ftnet.config.RewardsCfg`; the total is R_t = sum_i w_i r_i * dt (legged_gym's
convention, which Table I's weights follow). A new term is a new function decorated with ``@term``; it is switched
on by giving it a weight in the task config. The VHIP and support-polygon terms (Table I, red rows) and the
benchmark variants of Sec. IV-E are switched on together by ``RewardsCfg.heuristics``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable

import torch

from ftnet.envs import heuristics
from ftnet.config import RAMPED_TERMS, RewardsCfg

if TYPE_CHECKING:
    from ftnet.envs.state import EnvState

RewardFn = Callable[["EnvState"], torch.Tensor]
TERMS: dict[str, RewardFn] = {}
"""Every registered reward term, by name."""


def term(fn: RewardFn) -> RewardFn:
    """Register a reward term under its function name."""
    TERMS[fn.__name__] = fn
    return fn


# --- Table I, task terms ---------------------------------------------------------------------------------------
@term
def tracking_lin_vel(env: EnvState) -> torch.Tensor:
    """x,y velocity tracking: exp{-4 (v_xy - v_xy^cmd)^2} (base frame), with sigma = 0.25."""
    err = torch.sum(torch.square(env.commands[:, :2] - env.base_lin_vel[:, :2]), dim=1)
    return torch.exp(-err / env.cfg.rewards.tracking_sigma)


@term
def tracking_ang_vel(env: EnvState) -> torch.Tensor:
    """yaw velocity tracking: exp{-4 (omega_z - omega_z^cmd)^2}."""
    err = torch.square(env.commands[:, 2] - env.base_ang_vel[:, 2])
    return torch.exp(-err / env.cfg.rewards.tracking_sigma)


@term
def lin_vel_z(env: EnvState) -> torch.Tensor:
    """z velocity: v_z^2. Table I prints v_z; a signed v_z with a negative weight would reward falling, so the
    square (as in legged_gym, where the term comes from) is used."""
    return torch.square(env.base_lin_vel[:, 2])


@term
def ang_vel_xy(env: EnvState) -> torch.Tensor:
    """roll/pitch angular velocity: omega_x^2 + omega_y^2 (Table I prints (omega_x + omega_y)^2, legged_gym's
    sum of squares is meant: it penalises rocking in both axes independently)."""
    return torch.sum(torch.square(env.base_ang_vel[:, :2]), dim=1)


@term
def action_rate(env: EnvState) -> torch.Tensor:
    """action rate: sum_j (a_t - a_{t-1})^2."""
    return torch.sum(torch.square(env.actions - env.last_actions), dim=1)


@term
def joint_acc(env: EnvState) -> torch.Tensor:
    """joint acceleration: sum_j qddot^2, qddot by finite difference over one policy step."""
    return torch.sum(torch.square((env.dof_vel - env.last_dof_vel) / env.dt), dim=1)


@term
def feet_air_time(env: EnvState) -> torch.Tensor:
    """feet air time: sum_f (t_air,f - 0.5) at each touchdown; zero when the planar command is below 0.1 m/s."""
    target = env.cfg.rewards.feet_air_time_target
    rew = torch.sum((env.feet_air_time_at_touchdown - target) * env.feet_first_contact, dim=1)
    return rew * (torch.norm(env.commands[:, :2], dim=1) > 0.1)


def _cosmetic(env: EnvState, joints: torch.Tensor) -> torch.Tensor:
    return torch.sum(torch.square(env.dof_pos[:, joints] - env.default_dof_pos[joints]), dim=1)


@term
def joint_motion_cosmetic_front(env: EnvState) -> torch.Tensor:
    """joint motion cosmetic (front legs FR, FL): sum_j (q - q_init)^2."""
    return _cosmetic(env, env.front_joints)


@term
def joint_motion_cosmetic_rear(env: EnvState) -> torch.Tensor:
    """joint motion cosmetic (rear legs RR, RL): sum_j (q - q_init)^2."""
    return _cosmetic(env, env.rear_joints)


# --- Table I, heuristic terms (Sec. III-A.2) and the benchmark variants of Sec. IV-E ----------------------------
@term
def vhip_angle(env: EnvState) -> torch.Tensor:
    """VHIP angle theta (Eq. 3) between the z axis and the COP-COM segment."""
    return heuristics.vhip_angle(env.com, env.cop)


@term
def vhip_acceleration(env: EnvState) -> torch.Tensor:
    """VHIP acceleration squared, theta_ddot^2 (Eq. 4)."""
    return torch.square(heuristics.vhip_angular_acceleration(env.com, env.cop))


@term
def support_polygon_distance(env: EnvState) -> torch.Tensor:
    """Distance to the support polygon, max_i |d_i| (Eqs. 5-6)."""
    return heuristics.support_polygon_distance(env.com[:, :2], env.foot_pos[..., :2], env.foot_contact)


# Other forms of the same three ideas (not in Table I; the screening study of docs/reproduction.md compares them)
@term
def vhip_angle_deadzone(env: EnvState) -> torch.Tensor:
    """VHIP angle beyond a dead zone, max(theta - theta_0, 0) (Eq. 3; theta_0 = ``RewardsCfg.vhip_angle_deadzone``):
    the sway of a normal gait goes unpenalised, a pendulum tipping away from its COP does not."""
    return (heuristics.vhip_angle(env.com, env.cop) - env.cfg.rewards.vhip_angle_deadzone).clamp(min=0.0)


@term
def vhip_acceleration_abs(env: EnvState) -> torch.Tensor:
    """|theta_ddot| (Eq. 4) instead of its square: the rare large values of a fall weigh linearly."""
    return heuristics.vhip_angular_acceleration(env.com, env.cop).abs()


@term
def support_polygon_distance_fault(env: EnvState) -> torch.Tensor:
    """Eqs. 5-6 while a motor fault is in force, 0 otherwise: the term then shapes only the faulty gait."""
    return support_polygon_distance(env) * env.fault_active


@term
def support_polygon_margin(env: EnvState) -> torch.Tensor:
    """The support polygon's stability margin, the signed distance from COM^proj to its boundary (positive inside;
    :func:`ftnet.envs.heuristics.support_polygon_margin`): with a positive weight it rewards the wide base that Eq. 6's
    max distance to the edges penalises."""
    return heuristics.support_polygon_margin(env.com[:, :2], env.foot_pos[..., :2], env.foot_contact)


@term
def support_polygon_shortfall(env: EnvState) -> torch.Tensor:
    """How far COM^proj lies outside its support beyond ``RewardsCfg.support_shortfall_tolerance``, the tolerance
    itself on one foot or in flight (:func:`ftnet.envs.heuristics.support_polygon_shortfall`): a stability penalty
    no gait can game (issue 54: the rewarded margin made a pronk the best gait)."""
    return heuristics.support_polygon_shortfall(env.com[:, :2], env.foot_pos[..., :2], env.foot_contact,
                                                env.cfg.rewards.support_shortfall_tolerance)


@term
def feet_air_time_variance(env: EnvState) -> torch.Tensor:
    """Variance over the four feet of their air times plus that of their contact times, each the longer of the
    last finished phase and the current one, clipped at ``RewardsCfg.feet_air_time_variance_clip`` (the same idea
    as Isaac Lab's air-time variance penalty: a foot held up, or one that never lifts, stands out from the others;
    with the current phase counted, a foot that never touches down is seen too)."""
    clip = env.cfg.rewards.feet_air_time_variance_clip
    air = torch.maximum(env.feet_last_air_time, env.feet_air_time).clamp(max=clip)
    contact = torch.maximum(env.feet_last_contact_time, env.feet_contact_time).clamp(max=clip)
    return air.var(dim=1, unbiased=False) + contact.var(dim=1, unbiased=False)


@term
def zmp_com_distance(env: EnvState) -> torch.Tensor:
    """GCPO variant: ||ZMP - COM^proj|| (ZMP of the cart-table model, :func:`ftnet.envs.heuristics.zmp`)."""
    ground = env.terrain.height_at(env.com[:, :2])
    return torch.linalg.norm(heuristics.zmp(env.com, env.com_acc, ground) - env.com[:, :2], dim=-1)


@term
def failed_foot_contact(env: EnvState) -> torch.Tensor:
    """Not in the paper: the number of feet down on legs with a motor weaker than ``FaultCfg.s_thres`` (a severe
    failure, Eq. 8's F_s branch, the one whose calf Eq. 9 folds to its limit), 0 on a healthy robot. As a penalty
    it asks a robot with a severely failed leg to walk on the other three, as the paper's robot does after a
    complete failure (Sec. IV-B, Fig. 7), where the committed policies limp on the folded leg, its foot down most
    of the walk (docs/reproduction.md, after a complete failure)."""
    severe = (env.motor_strength.reshape(-1, 4, 3) < env.cfg.faults.s_thres).any(dim=-1)
    return (env.foot_contact & severe).float().sum(dim=-1)


@term
def fault_active(env: EnvState) -> torch.Tensor:
    """ACDR variant: 1 while a motor fault is in force, else 0."""
    return env.fault_active.float()


# --- weights by the paper's rule ------------------------------------------------------------------------------
def weights_by_share(means: dict[str, float], tracking_per_s: float, share: float) -> dict[str, float]:
    """Penalty weights set by Sec. III-A.1's rule, "based on their proportions to the major tracking terms": each
    term k costs ``share`` of the tracking reward on a reference gait,

        w_k = -share * tracking_per_s / mean(r_k),

    with mean(r_k) the term's raw mean per policy step on that gait and ``tracking_per_s`` its tracking reward
    (Table I's x,y and yaw terms, w_i r_i per second). E.g. a mean theta of 0.19 rad, tracking 1.44 per second and
    a share of 5 %: w = -0.05 * 1.44 / 0.19 = -0.38."""
    for k, m in means.items():
        if not m or m <= 0.0:
            raise ValueError(f"weights_by_share: term {k!r} needs a positive mean on the reference gait, got {m}")
    return {k: -share * tracking_per_s / m for k, m in means.items()}


# --- the manager -----------------------------------------------------------------------------------------------
class RewardManager:
    """Evaluates the weighted terms, keeps per-episode sums per term."""

    def __init__(self, cfg: RewardsCfg, dt: float, num_envs: int, device: torch.device) -> None:
        weights = cfg.all_weights()
        unknown = sorted(set(weights) - set(TERMS))
        if unknown:
            raise ValueError(f"unknown reward terms {unknown}; known: {sorted(TERMS)}")
        self.cfg = cfg
        unknown = sorted(set(cfg.monitor) - set(TERMS))
        if unknown:
            raise ValueError(f"unknown monitored terms {unknown}; known: {sorted(TERMS)}")
        self.names = [n for n, w in weights.items() if w != 0.0]
        self.scales = [weights[n] * dt for n in self.names]
        self.ramp = torch.ones((), device=device)
        """The heuristic terms' factor under ``RewardsCfg.heuristic_ramp`` (:meth:`set_iteration`), changed in place
        so that a recorded env step reads the current value."""
        ramped = RAMPED_TERMS if cfg.heuristic_ramp_terms is None else frozenset(cfg.heuristic_ramp_terms)
        self._ramped = torch.tensor([n in ramped for n in self.names], device=device)
        if cfg.heuristic_ramp is not None:
            self.set_iteration(0)
        self.episode_sums = torch.zeros(num_envs, len(self.names), device=device)
        """Per-episode sum of each weighted term, columns in the order of ``names``."""
        self.monitor_names = list(cfg.monitor)
        self.monitor_sums = torch.zeros(num_envs, len(self.monitor_names), device=device)
        """Per-episode sum of each monitored term's raw value r_i."""

    def set_iteration(self, iteration: int) -> float:
        """Set the heuristic terms' factor for PPO iteration ``iteration`` (``RewardsCfg.heuristic_ramp``: 0 until
        a, rising linearly to 1 at b); returns it. Without a ramp the factor stays 1."""
        if self.cfg.heuristic_ramp is None:
            return 1.0
        a, b = self.cfg.heuristic_ramp
        factor = min(1.0, max(0.0, (iteration - a) / (b - a)))
        self.ramp.fill_(factor)
        return factor

    def compute(self, env: EnvState, valid: torch.Tensor | None = None) -> torch.Tensor:
        """R_t = sum_i w_i dt r_i (num_envs,), clipped at zero if ``only_positive_rewards``; worlds not ``valid``
        (a blown-up physics state) get 0."""
        values = torch.stack([TERMS[n](env) * s for n, s in zip(self.names, self.scales)], dim=1)
        if self.cfg.heuristic_ramp is not None:
            values = values * torch.where(self._ramped, self.ramp, 1.0)
        if valid is not None:
            values = torch.where(valid.unsqueeze(1), values, 0.0)
        self.episode_sums += values
        if self.monitor_names:
            mon = torch.stack([TERMS[n](env) for n in self.monitor_names], dim=1)
            self.monitor_sums += mon if valid is None else torch.where(valid.unsqueeze(1), mon, 0.0)
        total = values.sum(dim=1)
        if self.cfg.only_positive_rewards:
            total = total.clamp(min=0.0)
        return total
