"""Sim-to-sim in MuJoCo's C engine: the same o_t as the env for the same state; faults; the trial metrics."""

from __future__ import annotations

import dataclasses

import mujoco
import pytest
import torch

from ftnet.envs.faults import FaultSpec
from ftnet.evaluation.sim2sim import Sim2Sim, main


@pytest.fixture(scope="module")
def exported(ft_task, tmp_path_factory):
    from ftnet.envs.env import Go1Env
    from ftnet.learning.runner import FTNetRunner

    cfg = dataclasses.replace(ft_task.env, num_envs=2, terrain=dataclasses.replace(ft_task.env.terrain, kind="flat"),
                              observations=dataclasses.replace(ft_task.env.observations, add_noise=False))
    env = Go1Env(cfg, "cpu")
    runner = FTNetRunner(env, ft_task.train.to_rsl_rl(), log_dir=None, device="cpu", task_name="go1_ft")
    d = tmp_path_factory.mktemp("export")
    runner.export(d)
    return env, d


def test_same_observation_as_the_env(exported, ft_task):
    env, d = exported
    flat = dataclasses.replace(ft_task, env=dataclasses.replace(
        ft_task.env, terrain=dataclasses.replace(ft_task.env.terrain, kind="flat")))
    s2s = Sim2Sim(d, flat)
    with torch.inference_mode():
        env.step(0.3 * torch.ones(2, 12))
    env.sim.forward()  # contacts and sensors at the current state in both engines
    env._refresh_state()
    env._compute_observations()
    s2s.data.qpos[:] = env.sim.qpos[0].double().numpy()
    s2s.data.qvel[:] = env.sim.qvel[0].double().numpy()
    mujoco.mj_forward(s2s.model, s2s.data)
    o_c = s2s.observe(env.commands[0], env.actions[0])
    o_w = env.get_observations()["policy"][0]
    assert torch.allclose(o_c[:45], o_w[:45], atol=1e-4)  # all but the contact booleans
    # contact booleans from touch sensors agree where the force is not near the 1 N threshold
    f = env.foot_force[0]
    clear = (f - 1.0).abs() > 0.5
    assert torch.equal(o_c[45:][clear], o_w[45:][clear])


def test_a_trial_runs_its_whole_horizon(exported, ft_task):
    """0.58 s is 29 policy steps, though 0.58 / 0.02 is 28.999999999999996 in floating point: a trial whose onset
    is spread to a non-round time must not lose its last step (it would then count as not recovered)."""
    _, d = exported
    assert len(Sim2Sim(d, ft_task).run(0.58, (0.0, 0.0, 0.0), [])) == 29


def test_fault_and_adaptor_rate(exported, ft_task):
    _, d = exported
    s2s = Sim2Sim(d, ft_task, adaptor_every=2)
    rec = s2s.run(0.3, (0.0, 0.0, 0.0), [FaultSpec(2, 0.0, 0.1)])
    assert rec[0]["alpha"][2] == 1.0 and rec[-1]["alpha"][2] == 0.0  # onset at 0.1 s = policy step 5
    assert s2s.model.actuator_gainprm[2, 0] == 0.0 and s2s.model.jnt_range[s2s._calf_jnt[0], 0] == -2.1


def test_cli_trials(exported, tmp_path):
    _, d = exported
    out = main(["--export", str(d), "--trials", "1", "--json", str(tmp_path / "s.json")])
    assert 0.0 <= out["SsR"] <= 100.0 and 0.0 <= out["FTL"] <= 100.0 and out["trials"] == 1
    assert out["terrain"] == "flat"  # ftnet.evaluation.table2's ground by default, so that the rates compare


def test_ground_is_the_evaluations_unless_asked(exported):
    """go1_ft trains on undulating ground (+-5 cm): --terrain task gives that heightfield, the default a plane."""
    from ftnet.registry import load_task

    _, d = exported
    out = main(["--export", str(d), "--terrain", "task", "--seconds", "0.1"])
    assert out["terrain"] == "undulating" and out["task"] == "go1_ft"
    flat = Sim2Sim(d, dataclasses.replace(load_task("go1_ft"), env=dataclasses.replace(
        load_task("go1_ft").env, terrain=dataclasses.replace(load_task("go1_ft").env.terrain, kind="flat"))))
    assert flat.model.nhfield == 0 and Sim2Sim(d, load_task("go1_ft")).model.nhfield == 1
    assert mujoco.mjtGeom.mjGEOM_PLANE in flat.model.geom_type


def test_fault_kinds_beyond_the_paper_in_c(exported, ft_task):
    """In MuJoCo C, as in the env: the FR calf locked at 0.1 s (policy step 5) is held within 0.02 rad of its angle
    then, with range q +- 1 mrad, the stiff limit and no motor torque; a stuck encoder reads its onset angle (o_t's
    scaled position) and velocity 0 from step 5 on while the joint moves."""
    from ftnet.envs.faults import parse_fault

    _, d = exported
    flat = dataclasses.replace(ft_task, env=dataclasses.replace(
        ft_task.env, terrain=dataclasses.replace(ft_task.env.terrain, kind="flat")))
    s2s = Sim2Sim(d, flat)
    rec = s2s.run(0.8, (0.35, 0.0, 0.0), list(parse_fault("FR_calf=lock@0.1")))
    q_lock = float(s2s.faults.lock_q[0, 2])
    assert q_lock == pytest.approx(rec[4]["joint_pos"][2], abs=1e-6)  # the angle after step 4, read at step 5
    assert max(abs(r["joint_pos"][2] - q_lock) for r in rec[5:]) < 0.02
    jnt = s2s._calf_jnt[0]
    assert s2s.model.jnt_range[jnt].tolist() == pytest.approx([q_lock - 0.001, q_lock + 0.001], abs=1e-6)
    assert s2s.model.jnt_solref[jnt].tolist() == pytest.approx([0.01, 1.0])
    assert s2s.model.actuator_gainprm[2, 0] == 0.0 and rec[-1]["alpha"][2] == 0.0
    rec = s2s.run(0.8, (0.35, 0.0, 0.0), list(parse_fault("FR_calf:enc=stuck@0.1")))
    assert s2s.model.jnt_range[jnt].tolist() == pytest.approx([-2.818, -0.888])  # the last trial's lock is gone
    read = [r["obs"][9 + 2] for r in rec]
    stuck = rec[4]["joint_pos"][2] - (-1.5)
    assert all(v == pytest.approx(stuck, abs=1e-6) for v in read[5:]) and all(r["obs"][21 + 2] == 0.0 for r in rec[5:])
    assert max(r["joint_pos"][2] for r in rec[5:]) - min(r["joint_pos"][2] for r in rec[5:]) > 0.01


def test_lying_on_the_ground_upright_is_a_fall():
    """By hand, 50 Hz records around a failure at 2 s (recovery window 2-4 s with EvalCfg's 2 s): a robot that
    lies down at 5 s with its trunk level (tilt 0, height 0.10 m) never reaches the old 1.2 rad tilt, yet it is down:
    the trial is not recovered and the run fell; one that stays at 0.30 m recovers; a trunk touching the ground
    counts as down whatever its height."""
    from ftnet.evaluation.protocols import EvalCfg
    from ftnet.evaluation.sim2sim import run_fell, trial_outcome

    cfg = EvalCfg(onset_s=2.0, recovery_s=2.0)

    def records(height_after, trunk_contact=False):
        return [{"t": (k + 1) * 0.02, "height": 0.30 if (k + 1) * 0.02 < 5.0 else height_after, "up": 1.0,
                 "vx": 0.3, "fell": False, "trunk_contact": trunk_contact and (k + 1) * 0.02 >= 5.0}
                for k in range(400)]  # 8 s: the window ends at 4 s, then 4 s of walking

    assert trial_outcome(records(0.30), cfg, 4.0)[0] and not run_fell(records(0.30), cfg)
    assert not trial_outcome(records(0.10), cfg, 4.0)[0] and run_fell(records(0.10), cfg)
    assert not trial_outcome(records(0.30, trunk_contact=True), cfg, 4.0)[0]
