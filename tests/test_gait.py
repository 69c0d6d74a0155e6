"""Gait measurements (ftnet.envs.gait, ftnet.evaluation.protocols.healthy_gait) against hand-made contact sequences and a scripted
robot that holds one foot up."""

from __future__ import annotations

import math

import pytest
import torch

from ftnet.envs.gait import LOG_KEYS, GaitCounter, feet_in_use, is_natural, on_three_feet, pattern_flags


def trot(k: int) -> list[bool]:
    """FR + RL on even steps, FL + RR on odd ones: every foot in contact half the time."""
    return [k % 2 == 0, k % 2 == 1, k % 2 == 1, k % 2 == 0]


# feet relative to the COM, heading frame: world 0 a wide base, world 1 every foot 2 cm ahead of the COM
WIDE = [[0.15, -0.1], [0.15, 0.1], [-0.2, -0.1], [-0.2, 0.1]]
NARROW = [[0.02, 0.0]] * 4


def test_counter_against_a_hand_made_sequence():
    """World 0 trots for 100 steps on a wide base; world 1 trots with RR never down and every foot 2 cm ahead of
    the COM, and a fault is in force from step 80. Healthy walking steps: 100 and 80. Pooled duty factors: FR
    (50 + 40) / 180 = 0.5, RR (50 + 0) / 180 = 5 / 18; world 1 walks on three feet, so the lifted-foot share is
    1 / 2. Foot offsets over the loaded steps: FR x (50 * 0.15 + 40 * 0.02) / 90 = 0.0922, y (50 * -0.1 + 40 * 0)
    / 90 = -0.0556; RR only world 0's, (-0.2, -0.1)."""
    g = GaitCounter(2, torch.device("cpu"))
    cmd = torch.tensor([[0.5, 0.0, 0.0], [0.3, 0.2, 0.0]])
    offsets = torch.tensor([WIDE, NARROW])
    for k in range(100):
        c = torch.tensor([trot(k), trot(k)])
        c[1, 2] = False
        g.update(c, cmd, torch.tensor([False, k >= 80]), offsets)
    assert g.steps.tolist() == [100.0, 80.0]
    assert g.duty()[1].tolist() == pytest.approx([0.5, 0.5, 0.0, 0.5])
    out = g.finished(torch.tensor([True, True]))
    fr_x, fl_y = (7.5 + 0.8) / 90, (5.0 + 0.0) / 90
    # the pattern over the 180 healthy steps: world 0's 100 are all one diagonal pair; world 1's 80 alternate
    # FR + RL (40, a diagonal pair) and FL alone (40, one foot down): never airborne, never all four alike
    expected = [0.5, 0.5, 5 / 18, 0.5, 0.5, fr_x, fr_x, -0.2, (-10.0 + 0.8) / 90, -fl_y, fl_y, -0.1, fl_y,
                0.0, 0.0, 140 / 180]
    assert out.tolist() == pytest.approx(expected)
    assert len(LOG_KEYS) == 16 and LOG_KEYS[2] == "Gait/duty_RR"
    assert LOG_KEYS[5] == "Gait/foot_x_FR" and LOG_KEYS[12] == "Gait/foot_y_RL"
    assert LOG_KEYS[13:] == ("Gait/airborne_share", "Gait/in_phase_share", "Gait/diagonal_share")
    # no episode ends: the last values stay; a reset world starts from zero
    assert g.finished(torch.tensor([False, False])).tolist() == pytest.approx(expected)
    g.reset(torch.tensor([False, True]))
    assert g.steps.tolist() == [100.0, 0.0] and g.contact_steps[1].sum() == 0.0 and g.offset_sums[1].abs().sum() == 0
    assert g.pattern_steps[1].sum() == 0.0


def _shares(sequence: list[list[bool]]) -> list[float]:
    """The airborne, in-phase and diagonal shares of a contact sequence (steps x 4 feet, FR FL RR RL)."""
    return pattern_flags(torch.tensor(sequence)).mean(0).tolist()


def test_gait_patterns_of_hand_made_sequences():
    """Five gaits, each a repeating cycle of steps (FR FL RR RL; 1 = down), worked by hand:

    * walk (lateral sequence, duty 0.75): RL, FL, RR, FR each up for 2 of 8 steps, three feet down always:
      airborne 0, in phase 0, diagonal 0; natural;
    * trot: FR + RL, then FL + RR: 0 / 0 / 1; natural;
    * flying trot: FR + RL 4 steps, flight 1, FL + RR 4, flight 1: airborne 2 / 10, in phase 2 / 10 (flight is all
      four up), diagonal 8 / 10; not natural (airborne 20 %);
    * pronk: all four down 2 steps, all up 2: 0.5 / 1 / 0; not natural;
    * a foot held up (RR never down): FR + RL, then FL alone: 0 / 0 / 0.5; natural by its pattern (its lifted foot
      is ``lifted_foot_share``'s to catch)."""
    walk = [[1, 1, 1, 0], [1, 1, 1, 0], [1, 0, 1, 1], [1, 0, 1, 1], [1, 1, 0, 1], [1, 1, 0, 1], [0, 1, 1, 1],
            [0, 1, 1, 1]]
    trot_ = [[1, 0, 0, 1], [0, 1, 1, 0]]
    flying = [[1, 0, 0, 1]] * 4 + [[0, 0, 0, 0]] + [[0, 1, 1, 0]] * 4 + [[0, 0, 0, 0]]
    pronk = [[1, 1, 1, 1]] * 2 + [[0, 0, 0, 0]] * 2
    lifted = [[1, 0, 0, 1], [0, 1, 0, 0]]
    cases = {"walk": (walk, [0.0, 0.0, 0.0], True), "trot": (trot_, [0.0, 0.0, 1.0], True),
             "flying trot": (flying, [0.2, 0.2, 0.8], False), "pronk": (pronk, [0.5, 1.0, 0.0], False),
             "lifted": (lifted, [0.0, 0.0, 0.5], True)}
    for name, (seq, shares, natural) in cases.items():
        got = _shares([[bool(x) for x in step] for step in seq])
        assert got == pytest.approx(shares), name
        assert bool(is_natural(got[0], got[1])) is natural, name
    # the line itself: airborne under 5 %, in phase at most 20 %
    assert is_natural(0.049, 0.2) and not is_natural(0.05, 0.0) and not is_natural(0.0, 0.21)


def test_foot_offsets_in_the_heading_frame():
    """A robot heading along +y (yaw pi/2) with a foot 0.2 m further along +y and 0.1 m along -x than its COM: that
    foot is 0.2 m ahead and 0.1 m to the left (-x is the robot's left when it faces +y); the COM's height does not
    matter."""
    from ftnet.envs.gait import foot_offsets

    yaw = math.pi / 2
    quat = torch.tensor([[math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]])
    com = torch.tensor([[1.0, 2.0, 0.3]])
    feet = torch.tensor([[[0.9, 2.2, 0.0]] * 4])
    assert foot_offsets(feet, com, quat)[0, 0].tolist() == pytest.approx([0.2, 0.1], abs=1e-6)


def test_standing_and_short_episodes_do_not_count():
    """A standing command (planar norm below 0.1 m/s) is not walking; an episode of fewer than 50 walking steps
    gives duty factors but no lifted-foot verdict."""
    g = GaitCounter(1, torch.device("cpu"))
    wide = torch.tensor([WIDE])
    for k in range(30):
        g.update(torch.tensor([trot(k)]), torch.tensor([[0.05, 0.0, 0.5]]), torch.tensor([False]), wide)
    assert g.steps.item() == 0.0
    for k in range(30):
        g.update(torch.tensor([[True, True, False, True]]), torch.tensor([[0.4, 0.0, 0.0]]), torch.tensor([False]),
                 wide)
    out = g.finished(torch.tensor([True]))
    assert out[:4].tolist() == pytest.approx([1.0, 1.0, 0.0, 1.0])
    assert out[4].item() == 0.0  # 30 < 50 steps: not judged


def test_feet_in_use_threshold():
    assert feet_in_use(torch.tensor([[0.5, 0.5, 0.25, 0.24], [0.6, 0.6, 0.6, 0.6]])).tolist() == [3, 4]


def test_three_feet_after_a_failure():
    """FR failed (index 0): FR held up (0.0, and 0.24 just under the 0.25 threshold) with the others in use is three
    feet; FR dragged along (0.3), a second foot held up (RR 0.1), or the wrong foot up (FL) is not; RL failed
    (index 3) with RL up is."""
    duty = torch.tensor([[0.0, 0.6, 0.5, 0.6], [0.24, 0.6, 0.6, 0.6], [0.3, 0.6, 0.6, 0.6], [0.0, 0.6, 0.1, 0.6],
                         [0.6, 0.0, 0.6, 0.6], [0.5, 0.5, 0.5, 0.1]])
    failed = torch.tensor([0, 0, 0, 0, 0, 3])
    assert on_three_feet(duty, failed).tolist() == [True, True, False, False, False, True]


def test_env_logs_gait(env):
    """The env's finished-episode log carries the Gait/ values."""
    _, _, _, extras = env.step(torch.zeros(env.num_envs, 12))
    assert set(LOG_KEYS) <= set(extras["log"])


def _tripod_action(n: int) -> torch.Tensor:
    """RR folded up (thigh 0.3, calf -2.8 rad) and FL's calf bent to -2.0 rad, so the trunk rests on FR, FL and
    RL (joint targets q_d = q_default + 0.25 a; defaults thigh 1.0, calf -1.5)."""
    a = torch.zeros(n, 12)
    a[:, 7] = (0.3 - 1.0) / 0.25
    a[:, 8] = (-2.8 + 1.5) / 0.25
    a[:, 5] = (-2.0 + 1.5) / 0.25
    return a


def test_healthy_gait_reports_a_held_up_foot(flat_task):
    """A scripted robot standing on three feet: RR's duty factor 0, the others in contact throughout, three feet in
    use; holding the default pose instead, all four. Neither moves (commanded 0.35 m/s), so neither walks, and a
    gait that does not walk is not natural whatever its contact pattern."""
    from ftnet.evaluation.protocols import EvalCfg, healthy_gait, make_eval_env

    cfg = EvalCfg()
    env = make_eval_env(flat_task, 2, "cpu", cfg)
    g = healthy_gait(env, lambda obs: _tripod_action(2), cfg, steps=200, skip=100)
    assert g["duty"]["RR"] == 0.0 and g["load_n"]["RR"] == 0.0
    assert min(g["duty"][leg] for leg in ("FR", "FL", "RL")) > 0.9
    assert g["feet_in_use"] == 3 and g["feet_in_use_per_world"] == [3, 3]
    # three feet down throughout: never airborne, never all four alike, never a diagonal pair alone
    assert (g["airborne_share"], g["in_phase_share"], g["diagonal_share"]) == (0.0, 0.0, 0.0)
    assert abs(g["mean_vx"]) < 0.05 and not g["walks"] and not g["natural"]  # a walk's pattern, standing still
    # the three loaded feet carry the robot's weight, m g = 12.74 * 9.81 = 125 N
    assert sum(g["load_n"].values()) == pytest.approx(125.0, rel=0.05)
    g = healthy_gait(env, lambda obs: torch.zeros(2, 12), cfg, steps=150, skip=100)
    assert g["feet_in_use"] == 4 and all(v == 1.0 for v in g["duty"].values())
    assert g["in_phase_share"] == 1.0 and not g["natural"]  # four feet down throughout is no gait
