"""ftnet.deploy: the Go1's wire format against Unitree's SDK binary, the simulated robot against the training model,
the deployment over UDP against sim-to-sim, each safety rule, the real-time schedule. Everything talks to 127.0.0.1
only: .ci/run runs the suite inside a network namespace with nothing but the loopback (``unshare -n``), and this
file sets FTNET_LOOPBACK_ONLY, so the transports refuse any other address."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch

os.environ["FTNET_LOOPBACK_ONLY"] = "1"

from ftnet.deploy.codec import (KD_MAX, KP_MAX, TAU_MAX, BadPacket, LowCmd, LowState, MODE_SERVO, Remote,  # noqa: E402
                                crc32_core, decode_low_cmd, decode_low_state, decode_remote, encode_low_cmd,
                                encode_low_state, encode_remote)
from ftnet.deploy.estimate import feet_in_body, trunk_height  # noqa: E402
from ftnet.deploy.runtime import (Controller, DeployCfg, PolicyBundle, collector_off, run_lockstep,  # noqa: E402
                                  run_realtime, summary)
from ftnet.deploy.safety import SafetyCfg, check_state, clamp_targets  # noqa: E402
from ftnet.deploy.served import Served  # noqa: E402
from ftnet.deploy.sim_robot import SimRobot, SimRobotServer  # noqa: E402
from ftnet.deploy.transport import UdpLink, check_address, free_udp_port  # noqa: E402
from ftnet import go1  # noqa: E402
from ftnet.envs.faults import FaultSpec, parse_faults  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
KP = np.array(go1.per_joint(go1.KP))


def sdk():
    """Unitree's SDK binding (.ci/run installs it; FTNET_REQUIRE_SDK makes its absence a failure)."""
    try:
        from unitree_legged_sdk import robot_interface
    except ImportError:
        if os.environ.get("FTNET_REQUIRE_SDK"):
            pytest.fail("unitree_legged_sdk is missing: pip install --no-deps unitree-legged-sdk==3.8.20231105")
        pytest.skip("unitree_legged_sdk is not installed")
    return robot_interface


def crc_bitwise(data: bytes) -> int:
    """The CRC as described, bit by bit: polynomial 0x04C11DB7, initial 0xFFFFFFFF, no final xor, over 32-bit
    little-endian words, each fed most significant bit first."""
    crc = 0xFFFFFFFF
    for (w,) in struct.iter_unpack("<I", data):
        for b in range(31, -1, -1):
            top = crc >> 31
            crc = (crc << 1) & 0xFFFFFFFF
            if top ^ ((w >> b) & 1):
                crc ^= 0x04C11DB7
    return crc


# --- the wire ---------------------------------------------------------------------------------------------------
def test_crc_is_the_described_one():
    rng = np.random.default_rng(0)
    for n in (4, 8, 608, 800):
        data = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
        assert crc32_core(data) == crc_bitwise(data)
    assert crc32_core(bytes(4)) == crc_bitwise(bytes(4)) != 0


def test_fixed_point_fields_saturate_instead_of_wrapping():
    """200 N m would go out as -14336 (200 x 256 wraps an i16): it goes out as the largest, 127.996; Kp 2000 as
    1023.97; Kd is truncated like the SDK's cast (2.1 -> 2.0625)."""
    c = LowCmd()
    c.tau[0], c.tau[1], c.kp[0], c.kd[0], c.kd[1] = 200.0, -200.0, 2000.0, 2.1, 5000.0
    d = decode_low_cmd(encode_low_cmd(c))
    assert d.tau[0] == pytest.approx(TAU_MAX) and d.tau[1] == pytest.approx(-TAU_MAX)
    assert d.kp[0] == pytest.approx(KP_MAX) and d.kd[1] == pytest.approx(KD_MAX) and d.kd[0] == 2.0625


def test_codec_against_the_sdk_binary():
    """On loopback: the SDK's LowCmd decodes to what it was told (and is byte for byte what this codec encodes);
    the SDK's GetRecv accepts this codec's LowState (sizes, offsets, scales, CRC); a corrupted one makes Recv()
    return -3 and leaves the SDK's state as it was, and this codec rejects it too."""
    ri = sdk()
    robot_port, local_port = free_udp_port(), free_udp_port()
    srv = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    srv.bind(("127.0.0.1", robot_port))
    srv.settimeout(2.0)
    udp = ri.UDP(0xFF, local_port, "127.0.0.1", robot_port)
    cmd, st = ri.LowCmd(), ri.LowState()
    udp.InitCmdData(cmd)
    rng = np.random.default_rng(1)
    ours = LowCmd()
    for j in range(12):
        m = cmd.motorCmd[j]
        ours.mode[j], ours.q[j], ours.dq[j] = MODE_SERVO, rng.uniform(-2, 2), rng.uniform(-5, 5)
        ours.tau[j], ours.kp[j], ours.kd[j] = rng.uniform(-20, 20), rng.uniform(0, 60), rng.uniform(0, 5)
        m.mode, m.q, m.dq, m.tau, m.Kp, m.Kd = (int(ours.mode[j]), float(ours.q[j]), float(ours.dq[j]),
                                                 float(ours.tau[j]), float(ours.kp[j]), float(ours.kd[j]))
    udp.SetSend(cmd)
    udp.Send()
    pkt, _ = srv.recvfrom(4096)
    assert len(pkt) == 614 and pkt[:3] == b"\xfe\xef\xff"
    got = decode_low_cmd(pkt)
    assert np.array_equal(got.mode, ours.mode)
    assert np.allclose(got.q, ours.q, atol=1e-6) and np.allclose(got.dq, ours.dq, atol=1e-6)
    assert np.all(np.abs(got.tau - ours.tau) < 1 / 256) and np.all(np.abs(got.kp - ours.kp) < 1 / 32)
    assert np.all((ours.kd - got.kd >= 0) & (ours.kd - got.kd < 1 / 16))  # truncated
    ours.q, ours.dq = ours.q.astype(np.float32).astype(np.float64), ours.dq.astype(np.float32).astype(np.float64)
    assert encode_low_cmd(ours) == pkt  # the same bytes as the SDK's
    state = LowState(quaternion=np.array([0.9, 0.1, -0.2, 0.3]), gyroscope=np.array([0.5, -1.5, 2.5]),
                     accelerometer=np.array([0.1, 0.2, 9.7]), rpy=np.array([0.01, -0.02, 0.03]),
                     q=rng.uniform(-2, 2, 12), dq=rng.uniform(-5, 5, 12), tau_est=rng.uniform(-20, 20, 12),
                     foot_force=np.array([100.0, 200.0, 300.0, 400.0]), tick=123456,
                     temperature=np.arange(40.0, 60.0), soc=37.0,
                     remote=encode_remote(Remote(frozenset({"start", "A"}), lx=0.25, ly=-0.5)))
    state.mode[:] = MODE_SERVO
    data = encode_low_state(state)
    assert len(data) == 807
    srv.sendto(data, ("127.0.0.1", local_port))
    time.sleep(0.05)
    assert udp.Recv() == 0
    udp.GetRecv(st)
    assert list(st.imu.quaternion) == pytest.approx([0.9, 0.1, -0.2, 0.3], abs=1e-6)
    assert list(st.imu.gyroscope) == pytest.approx([0.5, -1.5, 2.5], abs=1e-6)
    assert [st.motorState[j].q for j in range(12)] == pytest.approx(state.q, abs=1e-6)
    assert [st.motorState[j].tauEst for j in range(12)] == pytest.approx(state.tau_est, abs=1 / 256)
    assert list(st.footForce) == [100, 200, 300, 400] and st.tick == 123456
    assert [st.motorState[j].temperature for j in range(12)] == list(range(40, 52)) and st.bms.SOC == 37
    back = decode_low_state(data)
    assert list(back.temperature[:12]) == list(range(40, 52)) and back.soc == 37.0
    assert decode_remote(bytes(st.wirelessRemote)) == Remote(frozenset({"start", "A"}), lx=0.25, ly=-0.5)
    bad = bytearray(data)
    struct.pack_into("<I", bad, 755, 999)  # a changed tick, the CRC left as it was
    srv.sendto(bytes(bad), ("127.0.0.1", local_port))
    time.sleep(0.05)
    assert udp.Recv() == -3
    udp.GetRecv(st)
    assert st.tick == 123456
    with pytest.raises(BadPacket, match="CRC"):
        decode_low_state(bytes(bad))
    srv.close()


def test_transports_refuse_any_address_but_the_loopback():
    assert check_address("127.0.0.1") == "127.0.0.1"
    with pytest.raises(ValueError, match="only 127.0.0.1"):
        UdpLink("198.51.100.7", 8007)  # TEST-NET-2: refused before any socket is made


# --- the simulated robot ------------------------------------------------------------------------------------------
def test_the_motor_driver_law_is_the_training_models_pd():
    """Servo commands with Kp 30 / 50 / 50, Kd 2, tau 0 give, step for step, the training model's position actuators
    (the same doubles); mode 0 or Kp = Kd = 0 gives no torque."""
    from ftnet.config import TerrainCfg
    from ftnet.envs.scene import build_scene
    from ftnet.envs.terrain import Terrain

    robot = SimRobot()
    m = build_scene(Terrain(TerrainCfg(kind="flat")))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)
    rng = np.random.default_rng(0)
    for _ in range(100):
        tgt = (np.asarray(go1.DEFAULT_JOINT_POS) + 0.3 * rng.standard_normal(12)).astype(np.float32).astype(float)
        c = LowCmd()
        c.mode[:], c.q[:], c.kp[:], c.kd[:] = MODE_SERVO, tgt, KP, go1.KD
        robot.command(decode_low_cmd(encode_low_cmd(c)))
        robot.step()
        d.ctrl[:] = tgt
        mujoco.mj_step(m, d)
    assert np.array_equal(robot.data.qpos, d.qpos) and np.array_equal(robot.data.qvel, d.qvel)
    robot.command(LowCmd())  # mode 0
    robot.step()
    assert np.all(robot.data.actuator_force == 0.0)


def test_a_robot_side_failure_ignores_what_it_is_sent():
    """FR_calf=0.0@0.1 on the simulated robot: from 0.1 s after its first command the FR calf produces no torque
    whatever the command asks; the others still follow theirs. A stuck encoder reports the angle at its onset."""
    robot = SimRobot(faults=parse_faults(["FR_calf=0.0@0.1", "FL_thigh:enc=stuck@0.1"]))
    c = LowCmd()
    c.mode[:], c.q[:], c.kp[:], c.kd[:] = MODE_SERVO, go1.DEFAULT_JOINT_POS, KP, go1.KD
    c.q[2] += 0.5
    robot.command(c)
    for _ in range(40):  # 0.2 s
        robot.step()
    assert robot.data.actuator_force[2] == 0.0 and np.abs(robot.data.actuator_force[[1, 5, 8]]).max() > 0.1
    stuck = robot.state().q[4]
    for _ in range(20):
        robot.step()
    assert robot.state().q[4] == stuck and robot.data.qpos[7 + 4] != stuck


def test_unitree_sdk_drives_the_simulated_robot():
    """Unitree's own client on loopback: its commands reach the simulated robot (a servo target of +0.3 rad on the
    FR thigh moves that joint), and every state it gets back passes its CRC, with the tick advancing."""
    ri = sdk()
    robot = SimRobot()
    server = SimRobotServer(robot, port=free_udp_port()).start()
    udp = ri.UDP(0xFF, free_udp_port(), "127.0.0.1", server.port)
    cmd, st = ri.LowCmd(), ri.LowState()
    udp.InitCmdData(cmd)
    target = np.asarray(go1.DEFAULT_JOINT_POS, dtype=float)
    target[1] += 0.3
    ticks, bad = [], 0
    try:
        for _ in range(400):  # 0.8 s at 500 Hz
            for j in range(12):
                m = cmd.motorCmd[j]
                m.mode, m.q, m.dq, m.tau, m.Kp, m.Kd = MODE_SERVO, float(target[j]), 0.0, 0.0, float(KP[j]), 2.0
            udp.SetSend(cmd)
            udp.Send()
            time.sleep(0.002)
            got = udp.Recv()
            bad += got == -3
            if got == 0:
                udp.GetRecv(st)
                ticks.append(st.tick)
    finally:
        server.stop()
    assert bad == 0 and len(ticks) > 300 and ticks[-1] > ticks[0] + 500  # ms of simulated time
    assert abs(robot.data.qpos[7 + 1] - target[1]) < 0.1 and abs(st.motorState[1].q - target[1]) < 0.1


# --- the deployment ----------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def bundle(tmp_path_factory) -> PolicyBundle:
    """pretrained/go1_ft_acdr exported (play.py --export) with its deploy.json."""
    from ftnet.registry import load_task

    out = tmp_path_factory.mktemp("policy")
    r = subprocess.run([sys.executable, str(ROOT / "play.py"), "--load_run", "pretrained/go1_ft_acdr", "--export",
                        str(out), "--steps", "1", "--device", "cpu"], cwd=ROOT, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    PolicyBundle.write_meta(out, load_task("go1_ft_acdr"))
    return PolicyBundle(out)


def lockstep_run(bundle, seconds: float, cmd_faults=(), robot=None, at_policy_start=None, sdk_limits=False):
    """A lockstep deployment over UDP on loopback; returns (controller, robot, the robot's data at the policy's
    first step). The SDK's joint limits off by default: the targets are sim-to-sim's, for the step-for-step tests."""
    robot = robot or SimRobot()
    server = SimRobotServer(robot, lockstep=True).start()
    link = UdpLink("127.0.0.1", server.port)
    cfg = DeployCfg(comm_hz=1.0 / robot.dt, safety=SafetyCfg(sdk_limits=sdk_limits))
    ctrl = Controller(bundle, cfg, (0.35, 0.0, 0.0), list(cmd_faults), duration=seconds)
    start = {}
    step = ctrl.policy_step

    def first_step(now):
        if "data" not in start:
            start["data"] = mujoco.MjData(robot.model)
            mujoco.mj_copyData(start["data"], robot.model, robot.data)
            if at_policy_start:
                at_policy_start(robot)
        step(now)

    ctrl.policy_step = first_step
    try:
        run_lockstep(ctrl, link, 1.0 / robot.dt, seconds + 5.0)
    finally:
        link.close()
        server.stop()
    return ctrl, robot, start["data"]


def sim2sim(bundle, faults, start, seconds, fault_cfg=None):
    from ftnet.evaluation.sim2sim import Sim2Sim
    from ftnet.registry import load_task

    task = load_task("go1_ft_acdr")
    task = dataclasses.replace(task, env=dataclasses.replace(
        task.env, terrain=dataclasses.replace(task.env.terrain, kind="flat")))
    s2s = Sim2Sim(bundle.path, task)
    if fault_cfg is not None:
        s2s.faults_cfg = fault_cfg
    return s2s.run(seconds, (0.35, 0.0, 0.0), faults, start=start)


def test_lockstep_deployment_replays_sim2sim_step_for_step(bundle):
    """pretrained/go1_ft_acdr through the deploy path over UDP on loopback, the simulated robot's FR calf failing
    completely 2 s into the policy (Eq. 7 and Eq. 9, as the env fails it): the same observations and trajectory,
    bit for bit, as sim-to-sim from the same state for the 5 s; it walks on, and the state machine went passive,
    stand-up, stand, policy, damping."""
    def fail_in_2s(robot):
        robot.faults.set_scripted([FaultSpec(2, 0.0, robot.fault_steps * robot.dt + 2.0)])

    ctrl, robot, start = lockstep_run(bundle, 5.0, at_policy_start=fail_in_2s)
    assert ctrl.states == ["passive", "standup", "stand", "policy", "damping"]
    ref = sim2sim(bundle, parse_faults(["FR_calf=0.0@2"]), start, 5.0)
    assert len(ref) == 250 and len(ctrl.records) == 250
    for k in range(250):
        assert ctrl.records[k]["obs"] == ref[k]["obs"], k
    for k in range(249):  # a deploy record holds the state its step read, sim2sim's the state after it
        assert np.array_equal(np.float32(ref[k]["joint_pos"]), np.float32(ctrl.records[k + 1]["q"])), k
    assert not any(r["fell"] for r in ref)
    out = summary(ctrl)
    assert not out["fell"] and out["distance_m"] > 1.0 and out["safety_events"] == []


def test_command_level_and_robot_side_failures_move_alike(bundle):
    """The same complete FR calf failure 2 s into the policy, commanded (Kp, Kd, tau scaled by alpha = 0) to a
    healthy simulated robot, or the robot's own (Eq. 7 alone here: a dead motor has no Eq. 9 stop on a real robot),
    and sim-to-sim's Eq. 7 failure: the same motion, step for step."""
    from ftnet.config import FaultCfg

    eq7 = FaultCfg(s_thres=0.0)  # no calf is weaker than 0: Eq. 9 never applies
    commanded, _, start = lockstep_run(bundle, 4.0, cmd_faults=parse_faults(["FR_calf=0.0@2"]))
    robot = SimRobot(fault_cfg=eq7)
    own, _, start2 = lockstep_run(bundle, 4.0, robot=robot, at_policy_start=lambda r: r.faults.set_scripted(
        [FaultSpec(2, 0.0, r.fault_steps * r.dt + 2.0)]))
    ref = sim2sim(bundle, parse_faults(["FR_calf=0.0@2"]), start, 4.0, fault_cfg=eq7)
    assert [r["obs"] for r in commanded.records] == [r["obs"] for r in own.records] == [r["obs"] for r in ref]
    assert commanded.records[150]["alpha"][2] == 0.0 and own.records[150]["alpha"][2] == 1.0
    fired = robot.fault_events  # the robot's own failure, logged as it fired: FR_calf at alpha 0, 2 s into the policy
    assert fired[0]["weak_motors"] == ["FR_calf"] and fired[0]["alpha"] == {"FR_calf": 0.0}
    assert fired[0]["t"] == pytest.approx(start2.time + 2.0, abs=0.05)


def test_leg_kinematics_and_odometry_against_the_simulator(bundle):
    """The feet from the joint angles equal MuJoCo's feet (any pose); walking, the trunk's height above its stance
    feet and the distance by leg odometry are within 2 cm and 10 % of the simulator's."""
    from ftnet.config import TerrainCfg
    from ftnet.envs.scene import build_scene
    from ftnet.envs.terrain import Terrain

    m = build_scene(Terrain(TerrainCfg(kind="flat")))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(2)
    for _ in range(10):
        d.qpos[:] = 0.0
        d.qpos[3] = 1.0
        d.qpos[7:19] = np.asarray(go1.DEFAULT_JOINT_POS) + 0.4 * rng.standard_normal(12)
        mujoco.mj_kinematics(m, d)
        feet = np.array([d.geom_xpos[m.geom(f).id] for f in go1.FEET]) - [0.0, 0.0, 0.023]
        assert np.allclose(feet_in_body(d.qpos[7:19]), feet, atol=1e-12)
    robot = SimRobot()
    x0, truth = {}, []
    state = robot.state

    def state_and_truth():  # the trunk's true height with each state the robot reports
        truth.append(float(robot.data.qpos[2]))
        return state()

    robot.state = state_and_truth
    ctrl, robot, start = lockstep_run(bundle, 4.0, robot=robot, at_policy_start=lambda r: x0.update(
        xy=r.data.qpos[0:2].copy(), n=len(truth)))
    # record k read the state answered at policy tick k: the 4 k-th state since the policy started
    pairs = [(r["height_est"], truth[x0["n"] - 1 + 4 * r["k"]]) for r in ctrl.records if r["height_est"] is not None]
    err = np.abs(np.array(pairs)[:, 0] - np.array(pairs)[:, 1])
    assert len(pairs) > 150 and np.mean(err) < 0.02, np.mean(err)
    true = float(np.linalg.norm(robot.data.qpos[0:2] - x0["xy"]))
    assert abs(ctrl.odometry.distance_m - true) < 0.1 * true, (ctrl.odometry.distance_m, true)
    st = LowState(q=np.asarray(go1.DEFAULT_JOINT_POS, dtype=float))
    assert trunk_height(st.q, st.quaternion, np.zeros(4, bool)) is None  # no foot down: no height


# --- the safety layer ---------------------------------------------------------------------------------------------
def test_targets_clamped_to_the_ranges_and_the_torque_band():
    """By hand: a hip at q = 0, dq = 0 with Kp 30, limit 23.7: a target of 2.0 rad is first held to the range
    plus the margin (0.863 + 0.2), then to the band, 23.7 / 30 = 0.79 rad (and a hair past, so the driver
    saturates exactly); with dq = 1 and Kd 2 the band moves by Kd dq / Kp = 0.0667."""
    q, dq = np.zeros(12), np.zeros(12)
    q_des = np.asarray(go1.DEFAULT_JOINT_POS, dtype=float).copy()
    q[0] = q_des[0] = 0.0
    q_des[0] = 2.0
    out = clamp_targets(q_des, q, dq, KP, np.full(12, 2.0))
    assert out[0] == pytest.approx(23.7 / 30 * (1 + 1e-5))
    dq[0] = 1.0
    out = clamp_targets(q_des, q, dq, KP, np.full(12, 2.0))
    assert out[0] == pytest.approx((23.7 * (1 + 1e-5) + 2.0) / 30)
    small = q_des.copy()
    small[0] = 0.5
    assert clamp_targets(small, q, np.zeros(12), KP, np.full(12, 2.0))[0] == 0.5  # within both: untouched
    far = np.asarray(go1.DEFAULT_JOINT_POS, dtype=float).copy()
    far[2] = -0.5  # calf range upper -0.888: at most 0.2 past it, and the SDK's -0.837 is tighter
    assert clamp_targets(far, far, np.zeros(12), KP, np.full(12, 2.0), sdk_limits=False)[2] == pytest.approx(-0.688)
    assert clamp_targets(far, far, np.zeros(12), KP, np.full(12, 2.0))[2] == pytest.approx(-0.837)


def test_targets_within_the_sdks_joint_limits_and_a_torque_fraction():
    """go1_const.h's limits, by hand: a thigh target of 3.5 rad (inside the model's 4.501 + 0.2) goes out as 2.966,
    a hip's 1.06 as 1.047, a calf's -2.9 as -2.721 (each joint at its limit, so the torque band does not bind);
    with torque_fraction 0.5 a hip at 0 asked for 2 rad gets 0.5 x 23.7 / 30 = 0.395 rad."""
    q_des = np.asarray(go1.DEFAULT_JOINT_POS, dtype=float).copy()
    q_des[1], q_des[3], q_des[8] = 3.5, 1.06, -2.9
    at = q_des.copy()
    at[1], at[3], at[8] = 2.966, 1.047, -2.721
    out = clamp_targets(q_des, at, np.zeros(12), KP, np.full(12, 2.0))
    assert out[1] == pytest.approx(2.966) and out[3] == pytest.approx(1.047) and out[8] == pytest.approx(-2.721)
    q = np.asarray(go1.DEFAULT_JOINT_POS, dtype=float).copy()
    q[0], q_des[0] = 0.0, 2.0
    half = clamp_targets(q_des, q, np.zeros(12), KP, np.full(12, 2.0), limit=0.5 * np.array(go1.per_joint(go1.EFFORT_LIMIT)))
    assert half[0] == pytest.approx(0.5 * 23.7 / 30 * (1 + 1e-5))


def test_no_target_further_past_the_sdks_limits_than_the_joint():
    """By hand, Kp 50, Kd 2 (effort: thigh 23.7, calf 35.55 N m). An FR calf at -0.85 rad (inside the SDK's -0.837)
    turning at +30 rad/s, asked for -1.8: the torque band alone wants Kp (q_des - q) - Kd dq = -35.55, q_des =
    -0.85 + (60 - 35.55) / 50 = -0.361, past the stop and ahead of the joint; with the SDK's limits it gets -0.837
    (without them, sim-to-sim's targets, the band's -0.361 stands). An RR thigh lying at 4.03 rad (past 2.966),
    asked for 2.0: the band's 4.03 - 23.7 / 50 = 3.556 stands, between the stop and the joint. The same thigh at 3.2
    turning outward at +20 rad/s, asked for 2.966: the band would want 3.2 + (40 - 23.7) / 50 = 3.526, further out
    than the joint; it gets the joint's own 3.2."""
    kd, e = np.full(12, 2.0), 1 + 1e-5
    q = np.asarray(go1.DEFAULT_JOINT_POS, dtype=float).copy()
    q_des, dq = q.copy(), np.zeros(12)
    q[2], dq[2], q_des[2] = -0.85, 30.0, -1.8
    assert clamp_targets(q_des, q, dq, KP, kd)[2] == pytest.approx(-0.837)
    assert clamp_targets(q_des, q, dq, KP, kd, sdk_limits=False)[2] == pytest.approx(-0.85 + (60 - 35.55 * e) / 50)
    q, dq, q_des = np.asarray(go1.DEFAULT_JOINT_POS, dtype=float).copy(), np.zeros(12), q.copy()
    q_des[:] = q
    q[7], q_des[7] = 4.03, 2.0
    assert clamp_targets(q_des, q, dq, KP, kd)[7] == pytest.approx(4.03 - 23.7 * e / 50)
    q[7], dq[7], q_des[7] = 3.2, 20.0, 2.966
    assert clamp_targets(q_des, q, dq, KP, kd)[7] == pytest.approx(3.2)
    assert clamp_targets(q_des, q, dq, KP, kd, sdk_limits=False)[7] == pytest.approx(3.2 + (40 - 23.7 * e) / 50)


def test_hardware_rules_trip_on_range_temperature_and_battery():
    """A joint 0.2 rad past the SDK's limits (a calf at -2.95: 0.229 past -2.721) trips, one on its stop (a dead
    calf at -2.83: 0.109 past) does not; a motor at 80 C trips (limit 75); a battery at 5 % trips (limit 10), at 0 %
    it counts as not reported; a motor reporting its overheat mode trips."""
    cfg, level = SafetyCfg(), np.array([1.0, 0.0, 0.0, 0.0])
    q = np.asarray(go1.DEFAULT_JOINT_POS, dtype=float).copy()
    assert check_state(np.zeros(12), level, cfg, q=q, temperature=np.full(12, 40.0), soc=80.0) is None
    q[2] = -2.83
    assert check_state(np.zeros(12), level, cfg, q=q) is None
    q[2] = -2.95
    assert "FR_calf at -2.95 rad, 0.23 past the SDK's limits" == check_state(np.zeros(12), level, cfg, q=q)
    hot = np.full(12, 40.0)
    hot[7] = 80.0
    assert check_state(np.zeros(12), level, cfg, temperature=hot) == "RR_thigh motor at 80 C past 75"
    mode = np.full(12, MODE_SERVO)
    assert check_state(np.zeros(12), level, cfg, motor_mode=mode) is None
    mode[5] = 0x08  # comm.h: MotorState.mode, overheat
    assert check_state(np.zeros(12), level, cfg, motor_mode=mode) == "FL_calf motor in overheat mode (0x08)"
    assert check_state(np.zeros(12), level, cfg, soc=5.0) == "battery at 5 % below 10"
    assert check_state(np.zeros(12), level, cfg, soc=0.0) is None


def test_what_the_sdks_limits_cost_a_policy(bundle):
    """ACDR through a complete FR calf failure 2 s into 6 s of policy, its targets clamped to the SDK's joint limits
    or not: with them no target leaves the limits, and it walks on (no fall, at least 1 m by leg odometry) as it
    does without them."""
    from ftnet.deploy.safety import SDK_JOINT_HIGH, SDK_JOINT_LOW

    runs = {}
    for limits in (False, True):
        ctrl, _, _ = lockstep_run(bundle, 6.0, cmd_faults=parse_faults(["FR_calf=0.0@2"]), sdk_limits=limits)
        runs[limits] = (summary(ctrl), np.array([r["targets"] for r in ctrl.records]))
    for limits, (s, _) in runs.items():
        assert not s["fell"] and s["distance_m"] > 1.0 and not s["safety_events"], (limits, s["safety_events"])
    raw = runs[False][1]
    assert ((raw > SDK_JOINT_HIGH) | (raw < SDK_JOINT_LOW)).any()  # the policy asks past the SDK's limits


def test_state_rules():
    cfg = SafetyCfg()
    level = np.array([1.0, 0.0, 0.0, 0.0])
    assert check_state(np.zeros(12), level, cfg) is None
    tipped = np.array([np.cos(0.65), np.sin(0.65), 0.0, 0.0])  # 1.3 rad about x
    assert "tilt" in check_state(np.zeros(12), tipped, cfg)
    fast = np.zeros(12)
    fast[5] = 25.0  # calf limit 20.06 rad/s
    assert "FL_calf" in check_state(fast, level, cfg)
    assert "non-finite" in check_state(np.full(12, np.nan), level, cfg)


class ScriptedLink:
    """A link whose robot is a script: ``states(i)`` is the state of cycle i (None: nothing arrives)."""

    def __init__(self, states):
        self.states, self.i, self.sent = states, 0, []

    def recv(self):
        st = self.states(self.i)
        self.i += 1
        return st

    def wait(self, timeout):
        return self.recv()

    def send(self, cmd):
        self.sent.append(cmd)

    def close(self):
        pass


def standing(tick: int, **kw) -> LowState:
    st = LowState(q=np.asarray(go1.DEFAULT_JOINT_POS, dtype=float), tick=tick,
                  foot_force=np.full(4, 300.0), **kw)
    st.mode[:] = MODE_SERVO
    return st


@pytest.mark.parametrize("rule", ["stale", "tilt", "speed", "overheat", "nan_action", "deadline", "estop", "select"])
def test_each_rule_ends_in_damping(bundle, rule, monkeypatch):
    """Each rule, triggered while the policy runs (a scripted robot standing still, 200 Hz lockstep), ends in damping
    and says why; the commands from then on are damping (Kp 0, Kd > 0)."""
    trigger = 800  # cycles: stand-up 2 s + hold 0.5 s end at 500
    tipped = np.array([np.cos(0.7), np.sin(0.7), 0.0, 0.0])

    def states(i):
        if rule == "stale" and i >= trigger:
            return standing(trigger)  # the tick stops advancing
        st = standing(i * 5)
        if i >= trigger:
            if rule == "tilt":
                st.quaternion = tipped
            elif rule == "speed":
                st.dq[7] = 40.0
            elif rule == "overheat":
                st.mode[4] = 0x08
            elif rule == "estop":
                st.remote = encode_remote(Remote(frozenset({"L2", "B"})))
            elif rule == "select":
                st.remote = encode_remote(Remote(frozenset({"select"})))
        return st

    ctrl = Controller(bundle, DeployCfg(comm_hz=200.0), (0.0, 0.0, 0.0), duration=20.0)
    if rule == "nan_action":
        actor = bundle.actor
        monkeypatch.setattr(bundle, "actor", lambda o, e: np.full((1, 12), np.nan, dtype=np.float32)
                            if ctrl.t >= trigger / 200 else actor(o, e))
    link = ScriptedLink(states)
    if rule == "deadline":
        ctrl.policy_step = (lambda step: (lambda now: step(now) if now < trigger / 200 else None))(ctrl.policy_step)

        def on_tick(i, now):
            ctrl.check_deadline(now)
    else:
        on_tick = None
    run_lockstep(ctrl, link, 200.0, 6.0, on_tick=on_tick)
    assert "policy" in ctrl.states and ctrl.states[-1] == "damping"
    why = ctrl.events[-1]["why"]
    expect = {"stale": "stale state", "tilt": "tilt", "speed": "RR_thigh",
              "overheat": "FL_thigh motor in overheat mode", "nan_action": "non-finite action",
              "deadline": "missed policy deadline", "estop": "e-stop", "select": "e-stop"}[rule]
    assert expect in why, why
    last = link.sent[-1]
    assert np.all(last.kp == 0.0) and np.all(last.kd > 0.0)


def test_the_remote_starts_steers_and_stops(bundle):
    """Without --duration the operator drives: the remote's start stands the robot up, start again runs the policy,
    the left stick's forward push commands v_x (0.5 of 1.0 m/s), select stops it."""
    def states(i):
        chord = frozenset({"R1", "R2", "A"})
        buttons = chord if i in (10, 700) else frozenset({"start"}) if i == 400 else frozenset({"select"}) \
            if i >= 900 else frozenset()
        ly = 0.5 if 750 <= i < 850 else 0.03 if 850 <= i < 900 else 0.0
        return dataclasses.replace(standing(i * 5), remote=encode_remote(Remote(buttons, ly=ly)))

    ctrl = Controller(bundle, DeployCfg(comm_hz=200.0), (0.0, 0.0, 0.0))
    link = ScriptedLink(states)
    cmds = []
    run_lockstep(ctrl, link, 200.0, 5.6, on_tick=lambda i, now: cmds.append(ctrl.cmd.copy()))
    assert ctrl.states == ["passive", "standup", "stand", "policy", "damping"]
    assert [e["why"] for e in ctrl.events if "state" in e][:3] == ["remote: start", "standing", "remote: start"]
    assert cmds[800][0] == pytest.approx(0.5) and ctrl.events[-1]["why"] == "remote: e-stop"
    assert np.all(cmds[870] == 0.0)  # released into the deadband (0.03 < 0.05): the command is 0, not the old 0.5
    assert ctrl.done  # the e-stop's damping, then the end


def test_operator_keys_one_start_key_and_a_gentle_end(bundle):
    """s starts (passive -> stand up), anything else is ignored with a message, q stops; finish() takes a walking
    robot to the standing pose for hold_s, then damps, and the run is done half a second later."""
    import deploy

    ctrl = Controller(bundle, DeployCfg(comm_hz=200.0))
    assert "ignored 'stop'" in deploy.operator_key(ctrl, "stop\n") and ctrl.mode == "passive"
    ctrl.on_state(standing(1), 0.0)
    assert deploy.operator_key(ctrl, "s\n") == "start: passive -> standup"
    assert "ignored ''" in deploy.operator_key(ctrl, "\n") and ctrl.mode == "standup"
    assert deploy.operator_key(ctrl, "q") == "stop: damping" and ctrl.mode == "damping"

    ctrl = Controller(bundle, DeployCfg(comm_hz=200.0), (0.0, 0.0, 0.0), duration=20.0)
    run_lockstep(ctrl, ScriptedLink(lambda i: standing(i * 5)), 200.0, 6.0,
                 on_tick=lambda i, now: ctrl.finish("max_s: test") if i == 700 else None)
    assert ctrl.states == ["passive", "standup", "stand", "policy", "stand", "damping"] and ctrl.done
    t = {e["state"]: e["t"] for e in ctrl.events if "state" in e and e["t"] > 3.0}
    assert t["damping"] - t["stand"] == pytest.approx(ctrl.cfg.hold_s, abs=0.01)


def test_each_ending_has_its_reason_and_exit_code(bundle):
    """walked (the duration ran out), a fall (tipped past the limit), a safety rule (a joint too fast), the operator (the remote's e-stop), never started, and
    no state at all (a real-time run whose robot never answers: it gives up after no_state_s)."""
    from ftnet.deploy.runtime import EXIT_CODES, outcome

    def run(states, duration=3.0):
        ctrl = Controller(bundle, DeployCfg(comm_hz=200.0), (0.0, 0.0, 0.0), duration=duration)
        run_lockstep(ctrl, ScriptedLink(states), 200.0, 6.0)
        return outcome(ctrl, summary(ctrl))

    tipped = np.array([np.cos(0.7), np.sin(0.7), 0.0, 0.0])
    assert run(lambda i: standing(i * 5))[0] == "walked"
    assert run(lambda i: standing(i * 5, quaternion=tipped) if i >= 800 else standing(i * 5))[0] == "fell"  # tipped
    fast = np.zeros(12)
    fast[7] = 40.0
    ending, why = run(lambda i: standing(i * 5, dq=fast) if i >= 800 else standing(i * 5))
    assert ending == "stopped by a safety rule" and "RR_thigh at 40.0 rad/s" in why
    estop = encode_remote(Remote(frozenset({"L2", "B"})))
    assert run(lambda i: standing(i * 5, remote=estop) if i >= 800 else standing(i * 5))[0] == "stopped by the operator"
    assert run(lambda i: standing(i * 5), duration=None)[0] == "not started"
    ctrl = Controller(bundle, DeployCfg())
    t0 = time.monotonic()
    run_realtime(ctrl, ScriptedLink(lambda i: None), 30.0, no_state_s=0.5)
    assert time.monotonic() - t0 < 5.0 and outcome(ctrl, summary(ctrl))[0] == "no state"
    assert len(set(EXIT_CODES.values())) == len(EXIT_CODES) and EXIT_CODES["walked"] == 0


def test_sigint_damps_before_it_ends(bundle):
    """Ctrl-C in a real-time run: damping is sent before the threads stop."""
    robot = SimRobot()
    server = SimRobotServer(robot).start()
    link = UdpLink("127.0.0.1", server.port)
    ctrl = Controller(bundle, DeployCfg(), duration=30.0)
    calls = [0]

    def keyboard(c):
        calls[0] += 1
        if calls[0] == 50:  # 0.5 s in, the operator presses Ctrl-C
            raise KeyboardInterrupt

    try:
        run_realtime(ctrl, link, 10.0, keyboard=keyboard)
    finally:
        link.close()
        server.stop()
    assert ctrl.events[-1]["why"] == "SIGINT" and ctrl.states[-1] == "damping"
    assert robot.cmd.kp.max() == 0.0 and robot.cmd.kd.min() > 0.0  # the robot's last command damps


def test_realtime_three_rates(bundle):
    """A short real-time run against the simulated robot in real time: the three activities at their own rates
    (communication 500 Hz, policy 50 Hz, adaptor 25 Hz), with loose tolerances (CI has 2 cores)."""
    robot = Served("ftnet.deploy.sim_robot")  # a process of its own, as a robot is
    link = UdpLink("127.0.0.1", robot.port)
    ctrl = Controller(bundle, DeployCfg(adaptor_hz=25.0), (0.35, 0.0, 0.0), duration=2.0)
    try:
        run_realtime(ctrl, link, 30.0)
    finally:
        link.close()
        robot.stop()
    out = summary(ctrl)
    assert out["states"] == ["passive", "standup", "stand", "policy", "damping"]
    assert 250 < out["rate_hz"]["comm"] < 550, out["timing"]
    assert 35 < out["rate_hz"]["policy"] < 55, out["timing"]
    assert 17 < out["rate_hz"]["adaptor"] < 28, out["timing"]
    assert out["policy_steps"] > 60 and not out["fell"]


def test_commanded_weak_motors_as_the_fault_model_has_them():
    """The runtime's own weak motors (numpy, for the onboard runtime without torch) against the fault model's
    FaultState, step by step: FR_calf at alpha 0.3 from 2.0 s (policy step 100 at 50 Hz), RL_hip named twice (the
    later, alpha 0 from 0.5 s, step 25, holds), every other motor at 1."""
    from ftnet.deploy.runtime import CommandFaults
    from ftnet.envs.faults import FaultState

    specs = parse_faults(["FR_calf=0.3@2", "RL_hip=0.5@1", "RL_hip=0.0@0.5"])
    ours, ref = CommandFaults(specs, 0.02), FaultState(1, "cpu", 0.02)
    ref.set_scripted(specs)
    assert ours._state is None  # weak motors alone: no torch on this path
    q = np.asarray(go1.DEFAULT_JOINT_POS)
    for k in range(0, 200):
        got = ours.update(k, q)
        ref.update(torch.tensor([k]), torch.tensor(q, dtype=torch.float32)[None])
        assert np.array_equal(got, ref.strength[0].double().numpy()), k
        want = np.ones(12)
        want[2] = 0.3 if k >= 100 else 1.0
        want[9] = 0.0 if k >= 25 else 1.0
        assert np.allclose(got, want), k


def test_the_onnx_models_drive_as_the_torchscript_ones(bundle, tmp_path):
    """The ONNX backend (the onboard runtime's) against TorchScript on the same exported policy: E_phi and pi agree
    within 1e-5 on random inputs, and a lockstep run's every logged step, replayed through ONNX, gives its actions
    within 1e-4 (ftnet.deploy.replay --backend onnx)."""
    from ftnet.deploy.replay import replay

    onnx = PolicyBundle(bundle.path, "onnx")
    assert bundle.backend == "torchscript" and onnx.backend == "onnx"
    rng = np.random.default_rng(0)
    for _ in range(20):
        hist = rng.normal(size=(1, 30, 49)).astype(np.float32)
        o = rng.normal(size=(1, 49)).astype(np.float32)
        e_ts, e_ox = bundle.adaptor(hist), onnx.adaptor(hist)
        assert e_ts.dtype == e_ox.dtype == np.float32 and np.allclose(e_ts, e_ox, atol=1e-5)
        assert np.allclose(bundle.actor(o, e_ts), onnx.actor(o, e_ts), atol=1e-5)
    ctrl, _, _ = lockstep_run(bundle, 2.0)
    r = replay(ctrl.records, onnx, tol=1e-4)
    assert r["steps"] == 100 and r["first_action_divergence"] is None and r["max_action_diff"] < 1e-4


def test_the_runtime_needs_no_training_stack():
    """The runtime's modules and deploy.py's robot path import neither warp, mujoco_warp nor rsl-rl (nor MuJoCo):
    they install on the robot's computer."""
    code = ("import sys; sys.argv = ['deploy.py']; import ftnet.deploy.runtime, ftnet.deploy.transport; import deploy; "
            "print(sorted(m for m in ('warp', 'mujoco_warp', 'rsl_rl', 'mujoco') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr


def test_deploy_command_walks_on_through_a_failure(tmp_path, bundle):
    """The done-when run, shortened: deploy.py --robot sim with FR_calf=0.0 during the policy, lockstep (fast and
    exact on 2 cores): it walks on, ends with one line, and writes summary.json (fell, distance, the states in
    order, each thread's rate), log.json and the plots."""
    out = tmp_path / "deploy"
    r = subprocess.run([sys.executable, "deploy.py", "--load_run", str(bundle.path), "--robot", "sim", "--lockstep",
                        "--fault", "FR_calf=0.0@1.5", "--duration", "4", "--cmd", "0.35,0,0", "--log", str(out)], cwd=ROOT,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    last = r.stdout.strip().splitlines()[-1]
    assert last.startswith("[ftnet] walked") and "summary.json" in last
    assert "[ftnet] walked: 4.0 s of policy" in r.stdout  # the one-line reason
    s = json.loads((out / "summary.json").read_text())
    assert s["fell"] is False and s["distance_m"] > 0.8
    assert s["states"] == ["passive", "standup", "stand", "policy", "damping"]
    assert set(s["rate_hz"]) == {"comm", "policy", "adaptor"} and s["rate_hz"]["policy"] == pytest.approx(50.0)
    assert (out / "log.json").is_file() and (out / "velocity.png").is_file() and (out / "gait.png").is_file()
    r = subprocess.run([sys.executable, "deploy.py", "--load_run", str(bundle.path), "--robot", "go1"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "--robot_ip" in r.stderr  # no default robot address
    r = subprocess.run([sys.executable, "deploy.py", "--load_run", str(bundle.path), "--robot", "go1", "--robot_ip",
                        "127.0.0.1", "--duration", "5"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "--duration is for --robot sim" in r.stderr  # a real robot never starts by itself


def test_a_robot_that_never_answers_is_an_error(bundle, tmp_path):
    """deploy.py --robot go1 (Unitree's SDK) at a loopback port where nothing listens: after 3 s it says so in one
    line and exits 6 ("no state"), instead of reporting a walk of 0 s."""
    sdk()
    port, local = free_udp_port(), free_udp_port()
    r = subprocess.run([sys.executable, "deploy.py", "--load_run", str(bundle.path), "--robot", "go1", "--robot_ip",
                        "127.0.0.1", "--robot_port", str(port), "--local_port", str(local), "--log", str(tmp_path),
                        "--no_plot"], cwd=ROOT, capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert r.returncode == 6, r.stdout + r.stderr[-2000:]
    assert f"no state from Go1 at 127.0.0.1:{port}" in r.stdout
    assert json.loads((tmp_path / "summary.json").read_text())["ending"] == "no state"


def onboard_python() -> str:
    """The onboard runtime's interpreter: a Python 3.8 virtual environment with deploy-requirements.txt and the SDK,
    without torch (.ci/run makes it and sets FTNET_ONBOARD_PYTHON; FTNET_REQUIRE_ONBOARD makes its absence a
    failure)."""
    py = os.environ.get("FTNET_ONBOARD_PYTHON")
    if not py:
        if os.environ.get("FTNET_REQUIRE_ONBOARD"):
            pytest.fail("FTNET_ONBOARD_PYTHON is not set (.ci/run makes the onboard environment)")
        pytest.skip("no onboard environment (FTNET_ONBOARD_PYTHON)")
    return py


def test_the_onboard_runtime_walks_the_simulated_robot_through_a_failure(bundle, tmp_path):
    """The robot's computer as Unitree ships it runs Python 3.8 and no torch: deploy.py there, through Unitree's SDK
    and the ONNX models, drives the simulated robot (real time, 127.0.0.1) as an operator would: the remote's start
    chord stands it up, the chord again starts the policy at 0.35 m/s, the FR calf is cut 3 s in (alpha 0, commanded),
    and it walks on until --max_s, then stands and damps: exit 0, "walked", no fall, no safety event."""
    from conftest import load_script

    operator = load_script("deploy/realtime_onboard")
    py = onboard_python()
    probe = subprocess.run([py, "-c", "import sys, importlib.util as u; print(sys.version_info[:2] == (3, 8), "
                            "u.find_spec('torch') is None, u.find_spec('onnxruntime') is not None)"],
                           capture_output=True, text=True, timeout=60)
    assert probe.stdout.split() == ["True", "True", "True"], probe.stdout + probe.stderr
    robot = SimRobot()
    server = SimRobotServer(robot, port=free_udp_port()).start()
    out = tmp_path / "onboard"
    proc = subprocess.Popen([py, "deploy.py", "--load_run", str(bundle.path), "--robot", "go1", "--robot_ip",
                             "127.0.0.1", "--robot_port", str(server.port), "--local_port", str(free_udp_port()),
                             "--fault", "FR_calf=0.0@3", "--cmd", "0.35,0,0", "--max_s", "13", "--log", str(out),
                             "--no_plot"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL)

    try:
        with collector_off():  # this process hosts the robot's physics: no collector pause under it
            operator.operate(robot, server)  # the chord 2 s after the first command (stand up), again 3 s later
            stdout, stderr = proc.communicate(timeout=90)
    finally:
        proc.kill()
        server.stop()
    assert proc.returncode == 0, stdout[-2000:] + stderr[-2000:]
    assert "onnx" in stdout and "[ftnet] walked" in stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["runtime"]["python"].startswith("3.8.") and s["runtime"]["backend"] == "onnx"
    assert s["states"] == ["passive", "standup", "stand", "policy", "stand", "damping"], s["states"]
    assert not s["fell"] and s["safety_events"] == [] and s["policy_s"] > 5.0 and s["distance_m"] > 1.0
    records = json.loads((out / "log.json").read_text())["records"]
    cut = [r for r in records if r["t"] >= 3.0]
    assert cut and all(r["alpha"][2] == 0.0 for r in cut) and all(r["alpha"][2] == 1.0 for r in records if r["t"] < 2.9)
    assert sum(r["t"] >= 3.0 for r in records) > 100  # it walked on three legs for 2 s and more


class FlakyLink:
    """The simulated robot's link, whose ``send`` raises once, at its ``fail_at``-th call (a transient socket error
    that kills the communication thread)."""

    def __init__(self, link, fail_at: int) -> None:
        self.link, self.fail_at, self.calls, self.sent = link, fail_at, 0, []

    def recv(self):
        return self.link.recv()

    def send(self, cmd):
        self.calls += 1
        if self.calls == self.fail_at:
            raise OSError("sendto failed (test)")
        self.sent.append(cmd)
        self.link.send(cmd)

    def close(self):
        self.link.close()


def test_a_dead_communication_thread_is_caught_and_damping_still_goes_out(bundle):
    """Real time, the policy walking: the communication thread dies 3 s in (its send raises). The watchdog says so,
    and the damping is sent from the main thread (Kp 0, Kd > 0 in the last commands), not never; the run ends well
    before its 20 s. summary.json's runtime says torch ran on one thread and the collector was off."""
    robot = Served("ftnet.deploy.sim_robot")
    link = FlakyLink(UdpLink("127.0.0.1", robot.port), fail_at=1500)  # 500 Hz: 3 s in
    ctrl = Controller(bundle, DeployCfg(), (0.0, 0.0, 0.0), duration=20.0)
    t0 = time.monotonic()
    try:
        run_realtime(ctrl, link, 30.0)
    finally:
        link.close()
        robot.stop()
    assert time.monotonic() - t0 < 10.0
    why = [e["safety"] for e in ctrl.events if "safety" in e]
    assert why and why[0].startswith("watchdog: the comm thread died (OSError: sendto failed (test))"), why
    assert len(link.sent) > 1500 and np.all(link.sent[-1].kp == 0.0) and np.all(link.sent[-1].kd > 0.0)
    s = summary(ctrl)
    assert s["runtime"]["torch_threads"] == 1 and s["runtime"]["gc"] == "frozen and off during the run"


class HangingLink(FlakyLink):
    """The robot's link, whose ``send`` blocks ``hang_s`` once, at its ``hang_at``-th call (a communication thread
    that stops beating without dying; ``hung_at`` says when); every other call, the main thread's included, goes
    through, its time in ``sent_t``."""

    def __init__(self, link, hang_at: int, hang_s: float) -> None:
        super().__init__(link, fail_at=-1)
        self.hang_at, self.hang_s, self.hung_at, self.sent_t = hang_at, hang_s, None, []

    def send(self, cmd):
        if self.calls + 1 == self.hang_at:
            self.calls += 1
            self.hung_at = time.monotonic()
            time.sleep(self.hang_s)
            return
        super().send(cmd)
        self.sent_t.append(time.monotonic())


def test_a_communication_thread_that_stops_beating_is_damped_from_the_main_thread(bundle):
    """Real time, the policy walking: 3 s in, the communication thread's send blocks for 2 s (alive, not beating).
    The watchdog trips on its beat (the stale_s limit, 0.1 s) while the thread still hangs, and the damping goes out
    from the main thread: commands with Kp 0 and Kd > 0, the first within 0.3 s of the hang."""
    robot = Served("ftnet.deploy.sim_robot")
    link = HangingLink(UdpLink("127.0.0.1", robot.port), hang_at=1500, hang_s=2.0)  # 500 Hz: 3 s in
    ctrl = Controller(bundle, DeployCfg(), (0.3, 0.0, 0.0), duration=20.0)
    try:
        run_realtime(ctrl, link, 30.0)
    finally:
        link.close()
        robot.stop()
    why = [e["safety"] for e in ctrl.events if "safety" in e]
    assert why and why[0].startswith("watchdog: the comm thread missed its beat by "), why
    assert 0.1 <= float(why[0].split(" by ")[1].split(" s")[0]) < 0.3, why  # tripped at its limit, mid-hang
    after = [(t, c) for t, c in zip(link.sent_t, link.sent) if t > link.hung_at]
    damping = [t for t, c in after if np.all(c.kp == 0.0) and np.all(c.kd > 0.0)]
    assert len(damping) > 50 and len(damping) == len(after), (len(damping), len(after))
    assert damping[0] - link.hung_at < 0.3, damping[0] - link.hung_at


def test_the_simulated_robot_starts_afresh_for_each_client():
    """Lockstep, two clients one after the other: the second finds the robot back at its rest pose (the first
    left it pushed over), and both are logged, the second with a reset; a busy port is one line and exit 2."""
    robot = SimRobot()
    server = SimRobotServer(robot, lockstep=True).start()
    try:
        links = [UdpLink("127.0.0.1", server.port) for _ in range(2)]
        links[0].send(LowCmd())
        assert links[0].wait(2.0) is not None
        with server._lock:
            robot.data.qpos[2] = 0.1  # the first client's robot lies on the ground
        links[1].send(LowCmd())
        st = links[1].wait(2.0)
        assert st is not None and abs(robot.data.qpos[2] - 0.34) < 0.01
        assert [e["robot_reset"] for e in server.events] == [False, True]
        for link in links:
            link.close()
        r = subprocess.run([sys.executable, "-m", "ftnet.deploy.sim_robot", "--port", str(server.port), "--seconds",
                            "1"], cwd=ROOT, capture_output=True, text=True, timeout=120,
                           env={**os.environ, "PYTHONPATH": str(ROOT / "src")})
        assert r.returncode == 2 and f"cannot listen on 127.0.0.1:{server.port}" in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    finally:
        server.stop()


def test_a_dry_run_sends_no_gain_and_its_replay_matches(bundle, tmp_path):
    """A dry run (a scripted robot hanging still, 200 Hz lockstep): the state machine and the policy run, every
    command before the final damping has zero Kp, Kd and tau, and the would-be targets are logged and plotted;
    replaying the log through the same policy gives the same actions (max difference 0) and E_phi's latent from the
    logged history at every step (lockstep: the adaptor runs just before each policy step)."""
    import deploy
    from ftnet.deploy.replay import main as replay_main

    ctrl = Controller(bundle, DeployCfg(comm_hz=200.0, dry_run=True), (0.3, 0.0, 0.0), duration=2.0)
    link = ScriptedLink(lambda i: standing(i * 5))
    run_lockstep(ctrl, link, 200.0, 6.0)
    assert "policy" in ctrl.states and ctrl.policy_steps >= 99
    live = [c for c in link.sent if not np.all(c.kd == ctrl.cfg.damping_kd)]
    assert len(live) > 900 and all(np.all(c.kp == 0) and np.all(c.kd == 0) and np.all(c.tau == 0) for c in live)
    out = tmp_path / "dry"
    out.mkdir()
    result = summary(ctrl)
    assert result["dry_run"] is True
    deploy.write_log(out, ctrl, result)
    assert (out / "targets.png").is_file()
    rep = replay_main([str(out), "--json", str(tmp_path / "replay.json")])
    assert rep["steps"] == ctrl.policy_steps and rep["max_action_diff"] == 0.0
    assert rep["first_action_divergence"] is None and rep["latent_matches_history"] == 1.0


def test_standing_loads_are_the_simulated_robots():
    """contacts.STANDING_LOAD_N against the simulated robot held 2 s in the default pose by the PD law: each foot
    within 0.3 N, 125 N in all (12.74 kg x 9.81)."""
    from ftnet.deploy.codec import LowCmd
    from ftnet.deploy.contacts import STANDING_LOAD_N

    robot = SimRobot()
    c = LowCmd()
    c.mode[:] = MODE_SERVO
    c.q[:12], c.kp[:12], c.kd[:12] = go1.DEFAULT_JOINT_POS, KP, go1.KD
    robot.command(c)
    for _ in range(int(2.0 / robot.dt)):
        robot.step()
    loads = robot.state().foot_force / robot.foot_raw_per_newton
    assert loads == pytest.approx(STANDING_LOAD_N, abs=0.3) and sum(STANDING_LOAD_N) == pytest.approx(125.0, abs=0.1)


def test_feet_calibrated_per_foot_on_a_robot_with_offsets(bundle):
    """A simulated robot whose sensors read 150 / 80 / 200 / 120 raw in the air, 8 / 9 / 7 / 10 raw per newton,
    drifting 0.5 raw/s: hung up 2.5 s passive, stood up in the air, put down, 2.5 s standing; the fit (the c key)
    recovers each offset within 3 raw and each scale within 5 %; with it the hung feet read no contact and the
    standing ones all four, where the uncalibrated default (10 raw/N, no offset) calls every foot down in the air."""
    import deploy
    from ftnet.deploy.contacts import FootCalibration

    robot = SimRobot(foot_raw_per_newton=(8.0, 9.0, 7.0, 10.0), foot_offset_raw=(150.0, 80.0, 200.0, 120.0),
                     foot_drift_raw_per_s=(0.5, 0.5, 0.5, 0.5))
    robot.hung = True
    server = SimRobotServer(robot, lockstep=True).start()
    link = UdpLink("127.0.0.1", server.port)
    ctrl = Controller(bundle, DeployCfg(comm_hz=1.0 / robot.dt))
    hz = 1.0 / robot.dt
    msg = {}

    def script(i, now):
        if i == int(2.5 * hz):
            ctrl.start("test")  # stand up, still hung
        if i == int(5.0 * hz):
            robot.hung = False  # lowered to the ground, standing
        if i == int(8.0 * hz):
            msg["c"] = deploy.operator_key(ctrl, "c")
            msg["air"] = list(ctrl.foot_samples["passive"])[-1]
            msg["standing"] = list(ctrl.foot_samples["stand"])[-1]
            ctrl.stop("test")
    try:
        run_lockstep(ctrl, link, hz, 8.6, on_tick=script)
    finally:
        link.close()
        server.stop()
    cal = ctrl.contacts
    assert msg["c"].startswith("feet calibrated"), msg["c"]
    assert cal.offset_raw == pytest.approx((151.0, 81.0, 201.0, 121.0), abs=3.0)
    assert cal.raw_per_newton == pytest.approx((8.0, 9.0, 7.0, 10.0), rel=0.05)
    assert not cal.contact(msg["air"]).any() and FootCalibration.uniform(10.0).contact(msg["air"]).all()
    assert cal.contact(msg["standing"]).all()
    assert FootCalibration.read(bundle.path) == cal
    (bundle.path / "contacts.json").unlink()  # the module's bundle serves other tests


def test_a_bad_network_never_gets_an_unsafe_command(bundle):
    """scripts/deploy/impairments.py's rows, real time through the impairing proxy on loopback (3 s of walking
    each; the robot and the proxy each a process of its own): a 5 ms delay, 0-5 ms of jitter (which reorders), 10 % loss and bursts of bad-CRC datagrams leave it
    walking; a 0.3 s outage damps it on the stale-state rule (0.1 s); every command of every row is safe."""
    from conftest import load_script

    imp = load_script("deploy/impairments")
    for name, (r,) in imp.run_rows(bundle, imp.ROWS, 3.0).items():
        assert r["safe_commands"], (name, r["unsafe"])
        if name.startswith("outage"):
            assert r["ending"] == "stopped by a safety rule" and "stale state" in r["reason"], r
        else:  # it walks on: no safety rule, no fall (a loaded test machine may also slow its rates)
            assert r["ending"] in ("walked", "rates below target"), (name, r["reason"])
        if name.startswith("bad CRC"):
            assert r["bad_crc_dropped"] > 0 and r["proxy"]["corrupted"] > 0


def test_the_impaired_line_as_a_process_is_the_rows_impairment(capsys):
    """impairments.py hands each row to ``python -m ftnet.deploy.impair`` as flags: every field of the row's
    Impairment arrives as written (the outage's start and length, the burst, the seed), and a field left at None
    (no outage) stays None; the line prints where it listens, then its counts as one JSON line."""
    from conftest import load_script
    from ftnet.deploy import impair
    from ftnet.deploy.impair import Impairment

    imp = load_script("deploy/impairments")
    for row in (Impairment(delay_s=0.004, jitter_s=0.002, loss=0.25, crc_burst=7, crc_burst_every_s=0.5,
                           outage_at_s=1.5, outage_s=0.3, seed=11), Impairment(loss=0.1)):
        impair.main(["--to", "9", *imp.line_args(row), "--seconds", "0"])
        out = capsys.readouterr().out.splitlines()
        assert f"impaired line ({row!r}) listening on 127.0.0.1:" in out[0] and out[0].endswith("to 127.0.0.1:9")
        assert json.loads(out[-1]) == {"proxy": {"forwarded": 0, "dropped": 0, "corrupted": 0, "outage_dropped": 0}}


def test_a_served_process_says_why_it_did_not_start_and_goes_with_its_parent():
    """ftnet.deploy.served: a server that ends before it listens is an error with its own last words (here
    argparse's: the line needs --to); and a parent that dies (os._exit, no clean-up) takes its server with it."""
    with pytest.raises(RuntimeError, match="ftnet.deploy.impair ended .exit 2. before it listened: .*--to"):
        Served("ftnet.deploy.impair")
    parent = subprocess.run([sys.executable, "-c", "import os; from ftnet.deploy.served import Served; "
                             "s = Served('ftnet.deploy.impair', '--to', '9'); print(s.proc.pid, flush=True); os._exit(0)"],
                            capture_output=True, text=True, timeout=60, env={**os.environ, "PYTHONPATH": str(ROOT / "src")})
    pid = int(parent.stdout.split()[0])
    for _ in range(50):
        if not Path(f"/proc/{pid}").exists() or "zombie" in Path(f"/proc/{pid}/status").read_text():
            break
        time.sleep(0.1)
    else:
        os.kill(pid, signal.SIGKILL)
        raise AssertionError("the line outlived the process that started it")


def test_a_busy_local_port_is_an_error_not_a_deaf_run(bundle, tmp_path):
    """Unitree's SDK only prints "[Error] Bind ... failed" when its local port is taken and then hears nothing:
    deploy.py --robot go1 refuses first, one line and exit 2."""
    sdk()
    local = free_udp_port()
    held = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    held.bind(("127.0.0.1", local))  # the SDK binds every interface: a loopback holder is enough to block it
    try:
        r = subprocess.run([sys.executable, "deploy.py", "--load_run", str(bundle.path), "--robot", "go1",
                            "--robot_ip", "127.0.0.1", "--local_port", str(local), "--log", str(tmp_path)], cwd=ROOT,
                           capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    finally:
        held.close()
    assert r.returncode == 2 and f"the local UDP port {local} is in use" in r.stderr, r.stdout + r.stderr


def test_the_log_is_written_while_it_runs(bundle, tmp_path):
    """Real time: log.jsonl holds records while the robot still walks (a crash then keeps what ran), and at the end
    one line per record, the same as the records; with rt_priority, ctrl.runtime says whether SCHED_FIFO and
    mlockall were granted. The policy's deadline is 10 periods here, not 3: this test is about the log, and a
    2-core machine running the whole suite once stalled the policy thread 64 ms (the watchdog's own rule has its
    test, ``test_each_rule_ends_in_damping``)."""
    robot = Served("ftnet.deploy.sim_robot")
    link = UdpLink("127.0.0.1", robot.port)
    ctrl = Controller(bundle, DeployCfg(safety=SafetyCfg(deadline_periods=10.0)), (0.3, 0.0, 0.0), duration=3.0)
    path = tmp_path / "log.jsonl"
    seen = {}

    def peek(c):
        if "lines" not in seen and c.mode == "policy" and c.policy_steps > 40:
            time.sleep(0.6)  # one flush period
            seen["lines"] = len(path.read_text().splitlines())
    try:
        run_realtime(ctrl, link, 20.0, keyboard=peek, log_file=path, rt_priority=10)
    finally:
        link.close()
        robot.stop()
    assert seen.get("lines", 0) >= 20, (seen, ctrl.events)  # written while the policy ran, not at the end
    lines = [json.loads(x) for x in path.read_text().splitlines()]
    assert len(lines) == len(ctrl.records) and lines[-1]["k"] == ctrl.records[-1]["k"]
    # the real-time niceties, granted or not, each with its answer (as root on Linux both are granted)
    rt = ctrl.runtime
    assert rt["comm_sched_fifo"].startswith(("granted (priority 10)", "not granted"))
    assert rt["mlockall"].startswith(("granted", "not granted"))
