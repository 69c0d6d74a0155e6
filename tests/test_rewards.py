"""Table I terms against values worked out by hand, on a hand-made state."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest
import torch

from ftnet import rewards
from ftnet.config import RewardsCfg, TABLE_I_WEIGHTS
from ftnet.env import Go1Env


def state(**kw):
    base = dict(
        cfg=SimpleNamespace(rewards=RewardsCfg()),
        num_envs=1,
        device=torch.device("cpu"),
        dt=0.02,
        commands=torch.tensor([[0.5, 0.0, 0.0]]),
        base_lin_vel=torch.tensor([[0.5, 0.0, 0.0]]),
        base_ang_vel=torch.zeros(1, 3),
        actions=torch.zeros(1, 12),
        last_actions=torch.zeros(1, 12),
        dof_vel=torch.zeros(1, 12),
        last_dof_vel=torch.zeros(1, 12),
        dof_pos=torch.zeros(1, 12),
        default_dof_pos=torch.zeros(12),
        front_joints=torch.arange(0, 6),
        rear_joints=torch.arange(6, 12),
        feet_air_time_at_touchdown=torch.zeros(1, 4),
        feet_first_contact=torch.zeros(1, 4, dtype=torch.bool),
    )
    base.update(kw)
    return SimpleNamespace(**base)


def test_table_i_weights():
    assert dict(TABLE_I_WEIGHTS) == {
        "tracking_lin_vel": 1.0, "tracking_ang_vel": 0.5, "lin_vel_z": -2.0, "ang_vel_xy": -0.01,
        "action_rate": -0.02, "joint_acc": -2.5e-7, "feet_air_time": 0.6,
        "joint_motion_cosmetic_front": -0.05, "joint_motion_cosmetic_rear": -0.2,
    }
    assert set(TABLE_I_WEIGHTS) <= set(rewards.TERMS)


def test_tracking_terms():
    assert rewards.tracking_lin_vel(state()).item() == pytest.approx(1.0)
    # error 0.5 m/s in x: exp(-4 * 0.25) = e^-1
    s = state(base_lin_vel=torch.tensor([[0.0, 0.0, 0.0]]))
    assert rewards.tracking_lin_vel(s).item() == pytest.approx(math.exp(-1.0))
    s = state(commands=torch.tensor([[0.0, 0.0, 1.0]]), base_ang_vel=torch.tensor([[0.0, 0.0, 0.5]]))
    assert rewards.tracking_ang_vel(s).item() == pytest.approx(math.exp(-1.0))


def test_penalty_terms():
    s = state(base_lin_vel=torch.tensor([[0.0, 0.0, -0.3]]), base_ang_vel=torch.tensor([[0.2, -0.1, 5.0]]))
    assert rewards.lin_vel_z(s).item() == pytest.approx(0.09)
    assert rewards.ang_vel_xy(s).item() == pytest.approx(0.05)
    a = torch.zeros(1, 12)
    a[0, 3] = 0.5
    assert rewards.action_rate(state(actions=a)).item() == pytest.approx(0.25)
    dq = torch.zeros(1, 12)
    dq[0, 0] = 0.2  # 0.2 rad/s change over 0.02 s: 10 rad/s^2
    assert rewards.joint_acc(state(dof_vel=dq)).item() == pytest.approx(100.0)
    q = torch.zeros(1, 12)
    q[0, 1] = 0.3  # front
    q[0, 7] = 0.1  # rear
    assert rewards.joint_motion_cosmetic_front(state(dof_pos=q)).item() == pytest.approx(0.09)
    assert rewards.joint_motion_cosmetic_rear(state(dof_pos=q)).item() == pytest.approx(0.01)


def test_feet_air_time_bookkeeping():
    """FR lifts off for 0.4 s (20 steps) then lands: one reward of 0.4 - 0.5 = -0.1 at the touchdown step."""
    s = state(
        feet_air_time=torch.zeros(1, 4),
        last_foot_contact=torch.ones(1, 4, dtype=torch.bool),
        foot_contact=torch.ones(1, 4, dtype=torch.bool),
    )
    swing = torch.tensor([[False, True, True, True]])
    got = []
    for k in range(23):
        s.foot_contact = swing if 1 <= k <= 20 else torch.ones(1, 4, dtype=torch.bool)
        Go1Env._update_feet_air_time(s)
        got.append(rewards.feet_air_time(s).item())
    # contact is filtered over two steps, so the first airborne step is k = 2; airborne for 19 steps + the
    # touchdown step: t_air = 20 * 0.02 = 0.4 s
    assert got[21] == pytest.approx(0.4 - 0.5)
    assert sum(v != 0.0 for v in got) == 1
    # no reward while standing (planar command below 0.1 m/s)
    s.commands = torch.zeros(1, 3)
    s.feet_air_time_at_touchdown = torch.tensor([[0.4, 0.0, 0.0, 0.0]])
    s.feet_first_contact = torch.tensor([[True, False, False, False]])
    assert rewards.feet_air_time(s).item() == 0.0


def test_manager_weights_scale_by_dt_and_clip():
    cfg = RewardsCfg(weights={"tracking_lin_vel": 1.0, "lin_vel_z": -2.0}, only_positive_rewards=False, monitor=())
    m = rewards.RewardManager(cfg, dt=0.02, num_envs=1, device=torch.device("cpu"))
    s = state(base_lin_vel=torch.tensor([[0.5, 0.0, 1.0]]))
    # 1.0 * 0.02 * 1 + (-2.0) * 0.02 * 1.0 = -0.02
    assert m.compute(s).item() == pytest.approx(-0.02)
    clipped = rewards.RewardManager(RewardsCfg(weights=cfg.weights, monitor=()), 0.02, 1, torch.device("cpu"))
    assert clipped.compute(s).item() == 0.0
    with pytest.raises(ValueError, match="unknown reward terms"):
        rewards.RewardManager(RewardsCfg(weights={"nope": 1.0}), 0.02, 1, torch.device("cpu"))
