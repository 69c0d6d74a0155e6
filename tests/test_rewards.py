"""Table I terms against values worked out by hand, on a hand-made state."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import pytest
import torch

from ftnet.envs import rewards
from ftnet.config import RewardsCfg, TABLE_I_WEIGHTS
from ftnet.envs.env import Go1Env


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
        feet_contact_time=torch.zeros(1, 4),
        feet_last_air_time=torch.zeros(1, 4),
        feet_last_contact_time=torch.zeros(1, 4),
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
    # the last finished swing of FR: those 0.4 s; its last finished stance: steps 0 and 1 (the filter keeps the
    # contact of step 0 through step 1), 0.04 s; the other feet never lifted
    assert s.feet_last_air_time[0].tolist() == pytest.approx([0.4, 0.0, 0.0, 0.0])
    assert s.feet_last_contact_time[0].tolist() == pytest.approx([0.04, 0.0, 0.0, 0.0])
    assert s.feet_contact_time[0, 1].item() == pytest.approx(23 * 0.02)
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


def test_other_heuristic_forms():
    """theta = 0.3 rad at a 0.3 m pendulum: dead zone 0.3 - 0.1 = 0.2; |theta_ddot| = 9.81 sin(0.3) / 0.3 = 9.664."""
    com = torch.tensor([[0.3 * math.sin(0.3), 0.0, 0.3 * math.cos(0.3)]])
    square = torch.tensor([[[0.2, -0.1, 0.0], [0.2, 0.1, 0.0], [-0.2, -0.1, 0.0], [-0.2, 0.1, 0.0]]])
    s = state(com=com, cop=torch.zeros(1, 3), foot_pos=square, foot_contact=torch.ones(1, 4, dtype=torch.bool),
              fault_active=torch.tensor([False]))
    assert rewards.vhip_angle_deadzone(s).item() == pytest.approx(0.2, abs=1e-5)
    assert rewards.vhip_acceleration_abs(s).item() == pytest.approx(9.81 * math.sin(0.3) / 0.3, rel=1e-5)
    # COM^proj at (0.0887, 0) in the 0.4 x 0.2 m rectangle: farthest edge x = -0.2, 0.2887 m away; only under a fault
    assert rewards.support_polygon_distance_fault(s).item() == 0.0
    s.fault_active = torch.tensor([True])
    assert rewards.support_polygon_distance_fault(s).item() == pytest.approx(0.2 + 0.3 * math.sin(0.3), rel=1e-5)


def test_feet_air_time_variance():
    """Air times 0.8 (clipped to 0.5), 0.3, 0.3, 0.3 s: mean 0.35, variance (0.15^2 + 3 * 0.05^2) / 4 = 0.0075; equal
    contact times add nothing. A foot up for longer than its last swing counts with its current air time."""
    s = state(feet_last_air_time=torch.tensor([[0.8, 0.3, 0.3, 0.3]]), feet_air_time=torch.zeros(1, 4),
              feet_last_contact_time=torch.full((1, 4), 0.2), feet_contact_time=torch.zeros(1, 4))
    assert rewards.feet_air_time_variance(s).item() == pytest.approx(0.0075)
    s.feet_last_air_time = torch.full((1, 4), 0.3)
    s.feet_air_time = torch.tensor([[0.0, 0.0, 0.7, 0.0]])  # RR in the air for 0.7 s now
    assert rewards.feet_air_time_variance(s).item() == pytest.approx(0.0075)


def test_weights_by_share():
    """Sec. III-A.1's rule: theta's mean 0.19 rad, tracking 1.44 per second, 5 %: w = -0.05 * 1.44 / 0.19."""
    w = rewards.weights_by_share({"vhip_angle": 0.19, "vhip_acceleration": 36.0}, 1.44, 0.05)
    assert w == pytest.approx({"vhip_angle": -0.378947, "vhip_acceleration": -0.002})
    with pytest.raises(ValueError, match="positive mean"):
        rewards.weights_by_share({"vhip_angle": 0.0}, 1.44, 0.05)


def test_set_weights_override_the_heuristic_variant():
    """A weight given in RewardsCfg.weights wins over the heuristic variant's (train.py --reward)."""
    cfg = RewardsCfg(heuristics="ftnet", weights={**TABLE_I_WEIGHTS, "vhip_acceleration": 0.0, "vhip_angle": -0.4})
    w = cfg.all_weights()
    assert w["vhip_acceleration"] == 0.0 and w["vhip_angle"] == -0.4 and w["support_polygon_distance"] == -0.01
    m = rewards.RewardManager(cfg, 0.02, 1, torch.device("cpu"))
    assert "vhip_acceleration" not in m.names and "vhip_angle" in m.names


def test_heuristic_ramp_scales_only_the_heuristic_terms():
    """heuristic_ramp (10, 20): tracking (exp(0) = 1, weight 1) gives 0.02 per step whatever the iteration; ACDR's
    fault penalty (1 under a fault, weight -0.1, x dt 0.02 = -0.002) enters at factor 0 until iteration 10, 0.5 at
    iteration 15 (-0.001) and full from 20 on. Without a ramp the factor stays 1."""
    cfg = RewardsCfg(weights={"tracking_lin_vel": 1.0, "fault_active": -0.1}, only_positive_rewards=False,
                     monitor=(), heuristic_ramp=(10, 20))
    m = rewards.RewardManager(cfg, dt=0.02, num_envs=1, device=torch.device("cpu"))
    s = state(fault_active=torch.tensor([True]))
    assert m.compute(s).item() == pytest.approx(0.02)  # a new manager starts at iteration 0
    assert m.set_iteration(15) == 0.5 and m.compute(s).item() == pytest.approx(0.019)
    assert m.set_iteration(25) == 1.0 and m.compute(s).item() == pytest.approx(0.018)
    plain = rewards.RewardManager(RewardsCfg(weights=cfg.weights, only_positive_rewards=False, monitor=()), 0.02, 1,
                                  torch.device("cpu"))
    assert plain.set_iteration(0) == 1.0 and plain.compute(s).item() == pytest.approx(0.018)
    with pytest.raises(ValueError, match="heuristic_ramp"):
        RewardsCfg(heuristic_ramp=(20, 20))


def test_heuristic_ramp_terms_ramps_only_the_named_term():
    """go1_ft_acdr_liftramp's form: ACDR's fault penalty (-0.1) at full weight from the start and the failed foot's
    penalty (-1.0, here one foot down on the leg whose calf is at alpha 0.05 < s_thres 0.1) ramped over 200-400.
    Per step, dt 0.02: tracking +0.02, ACDR -0.002, the failed foot -0.02 x factor: 0.018 at iteration 0, 0.008 at
    300 (factor 0.5), -0.002 from 400 on. A name that is not a heuristic term is refused."""
    cfg = RewardsCfg(weights={"tracking_lin_vel": 1.0, "fault_active": -0.1, "failed_foot_contact": -1.0},
                     only_positive_rewards=False, monitor=(), heuristic_ramp=(200, 400),
                     heuristic_ramp_terms=("failed_foot_contact",))
    m = rewards.RewardManager(cfg, dt=0.02, num_envs=1, device=torch.device("cpu"))
    strength = torch.ones(1, 12)
    strength[0, 2] = 0.05  # FR calf
    s = state(cfg=SimpleNamespace(rewards=cfg, faults=SimpleNamespace(s_thres=0.1)), fault_active=torch.tensor([True]),
              motor_strength=strength, foot_contact=torch.tensor([[True, True, False, True]]))
    assert m.compute(s).item() == pytest.approx(0.018)
    assert m.set_iteration(300) == 0.5 and m.compute(s).item() == pytest.approx(0.008)
    assert m.set_iteration(400) == 1.0 and m.compute(s).item() == pytest.approx(-0.002)
    with pytest.raises(ValueError, match="heuristic_ramp_terms"):
        RewardsCfg(heuristic_ramp=(0, 1), heuristic_ramp_terms=("tracking_lin_vel",))


def test_a_recorded_step_reads_the_ramp_set_between_steps():
    """go1_ft_paper_ramp with the env step recorded (the CPU stand-in of the CUDA graph): at iteration 0 its three
    heuristic terms add nothing to the episode sums; set to iteration 300 between replays, they do, as the eager
    env's do."""
    import dataclasses

    from ftnet.config import RAMPED_TERMS
    from ftnet.registry import load_task

    task = load_task("go1_ft_paper_ramp")
    cfg = dataclasses.replace(task.env, num_envs=2, sim=dataclasses.replace(task.env.sim, capture_env_step=True))
    env = Go1Env(cfg, "cpu")
    rm = env.reward_manager
    cols = [i for i, n in enumerate(rm.names) if n in RAMPED_TERMS]
    assert sorted(rm.names[i] for i in cols) == ["support_polygon_distance", "vhip_acceleration", "vhip_angle"]
    gen = torch.Generator().manual_seed(0)
    for _ in range(5):
        env.step(0.5 * torch.randn(2, 12, generator=gen))
    assert env._step_graph.recorded and float(rm.episode_sums[:, cols].abs().sum()) == 0.0
    rm.set_iteration(300)
    for _ in range(5):
        env.step(0.5 * torch.randn(2, 12, generator=gen))
    assert float(rm.episode_sums[:, cols].abs().sum()) > 0.0


def test_paper_noclip_keeps_a_negative_total():
    """go1_ft_paper_noclip is go1_ft_paper with the clip off and nothing else changed: a step with tracking error
    1 m/s (exp(-1 / 0.25) = 0.0183, weight 1) and a VHIP angle of 0.3 rad at a 0.3 m pendulum (Table I: -0.015 *
    0.3) gives 0.02 * (0.0183 - 0.0045) > 0 for those two terms, but with vertical speed 1 m/s (lin_vel_z -2) the
    total is 0.02 * (0.0183 - 0.0045 - 2) < 0: clipped to 0 by go1_ft_paper, kept by go1_ft_paper_noclip."""
    from ftnet.registry import load_task

    paper, noclip = load_task("go1_ft_paper").env.rewards, load_task("go1_ft_paper_noclip").env.rewards
    assert paper.only_positive_rewards and not noclip.only_positive_rewards
    assert noclip.all_weights() == paper.all_weights()
    assert noclip.heuristic_ramp is None and noclip.heuristics == paper.heuristics
    weights = {"tracking_lin_vel": 1.0, "lin_vel_z": -2.0, "vhip_angle": -0.015}
    com = torch.tensor([[0.3 * math.sin(0.3), 0.0, 0.3 * math.cos(0.3)]])
    s = state(base_lin_vel=torch.tensor([[1.0, 0.0, 1.0]]), commands=torch.tensor([[0.0, 0.0, 0.0]]), com=com,
              cop=torch.zeros(1, 3))
    expect = 0.02 * (math.exp(-1.0 / 0.25) - 0.015 * 0.3 - 2.0)
    for cfg, total in ((noclip, expect), (paper, 0.0)):
        m = rewards.RewardManager(dataclasses.replace(cfg, weights=weights, heuristics="none", monitor=()), 0.02, 1,
                                  torch.device("cpu"))
        assert m.compute(s).item() == pytest.approx(total, abs=1e-6)


def test_failed_foot_contact_counts_the_feet_down_on_severely_failed_legs():
    """s_thres 0.1 (Eq. 8): a healthy robot on four feet 0; FR calf at 0.05 with FR down 1; FL hip at 0 with every
    foot down 1, RL's thigh at 0.5 (a partial failure) not counted; FR calf at 0 and RR calf at 0.09, all down, 2;
    FR calf at exactly 0.1 (not below s_thres) 0; FR calf at 0 with FR held up 0."""
    from ftnet.config import FaultCfg

    alpha = torch.ones(6, 12)
    alpha[1, 2] = 0.05
    alpha[2, 3], alpha[2, 10] = 0.0, 0.5
    alpha[3, 2], alpha[3, 8] = 0.0, 0.09
    alpha[4, 2] = 0.1
    alpha[5, 2] = 0.0
    down = torch.ones(6, 4, dtype=torch.bool)
    down[1, 3] = False
    down[5, 0] = False
    s = SimpleNamespace(cfg=SimpleNamespace(faults=FaultCfg()), motor_strength=alpha, foot_contact=down)
    assert rewards.failed_foot_contact(s).tolist() == [0.0, 1.0, 1.0, 2.0, 0.0, 0.0]
