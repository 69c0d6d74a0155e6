"""The deployment's safety layer: what it refuses to send, and when it gives up and damps the motors.

Each rule is a pure function of the latest state and command, so that each is tested on its own
(``tests/test_deploy.py``):

* targets clamped to the joint ranges (:data:`ftnet.go1.JOINT_RANGE`) widened by ``RANGE_MARGIN`` and to the
  limits the robot's own SDK sets (:data:`SDK_JOINT_LOW`, :data:`SDK_JOINT_HIGH`), and to the band that keeps the PD
  torque Kp (q_des - q) - Kd dq within ``torque_fraction`` of the motor's effort limit (:func:`clamp_targets`);
  torque and gains saturated before encoding (:func:`ftnet.deploy.codec.encode_low_cmd`: the wire's fixed-point
  fields wrap);
* damping on: stale state (the robot's tick not advancing for ``stale_s``), tilt past the env's limit, a joint
  speed past its limit, a joint past the SDK's limits, a motor too hot, a battery too low, a non-finite action, a
  missed policy deadline, an e-stop (the remote, the keyboard) or SIGINT (:func:`check_state`, ``Controller``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ftnet import go1

RANGE_MARGIN = 0.2
"""How far (rad) past a joint's range a target may go. The training env never clamps its targets, and its policies
use targets past the stops to hold a joint there (``pretrained/go1_ft_acdr`` commands its calves up to 0.14 rad
past their upper limit through a calf failure): clamping at the range would change what they learned; 0.2 rad lets
the PD law push a joint against its stop with at most Kp x 0.2 (10 N m on a thigh or calf)."""

SDK_JOINT_LIMITS = {"hip": (-1.047, 1.047), "thigh": (-0.663, 2.966), "calf": (-2.721, -0.837)}
"""The Go1's joint limits in Unitree's SDK (``unitree_legged_sdk`` v3.8, ``go1_const.h``: go1_Hip_min/max,
go1_Thigh_min/max, go1_Calf_min/max), the robot's own stops. Inside the model's ranges widened by ``RANGE_MARGIN``
except where they are tighter: the hip at +-1.047 (the model's +-0.863 + 0.2 = +-1.063), the thigh at -0.663 and
2.966 (-0.886 and 4.701), the calf at -2.721 and -0.837 (-3.018 and -0.688): a calf held 0.14 rad past the model's
upper limit (-0.748) is held at -0.837 instead."""
SDK_JOINT_LOW = np.array([SDK_JOINT_LIMITS[j][0] for j in go1.JOINT_TYPES] * 4)
SDK_JOINT_HIGH = np.array([SDK_JOINT_LIMITS[j][1] for j in go1.JOINT_TYPES] * 4)

BAND_MARGIN = 1e-5
"""Where the torque band binds, q_des is set this share of the limit past its edge: the motor driver then saturates
at exactly its limit (as the training model's clamp does) despite the f32 rounding of q_des on the wire."""


@dataclass(frozen=True)
class SafetyCfg:
    stale_s: float = 0.1
    """Damp when the robot's tick has not advanced for this long (s): no state is coming."""
    max_tilt: float = 1.2
    """Damp past this angle between the trunk's up axis and the vertical (rad; the training env's termination)."""
    joint_speed_factor: float = 1.0
    """Damp when a joint turns faster than this times its velocity limit (:data:`ftnet.go1.VELOCITY_LIMIT`)."""
    deadline_periods: float = 3.0
    """Damp when the policy has not produced an action for this many of its periods."""
    sdk_limits: bool = True
    """Clamp the targets to the SDK's joint limits too (:data:`SDK_JOINT_LIMITS`). Off, the targets are those of
    sim-to-sim (the model's ranges plus ``RANGE_MARGIN``), which the replay tests compare step for step."""
    torque_fraction: float = 1.0
    """Targets keep |Kp (q_des - q) - Kd dq| within this share of each motor's effort limit (the training env's
    clip is 1.0): below 1 a softer robot than the one trained, in the spirit of the SDK's ``PowerProtect``."""
    range_margin: float = 0.2
    """Damp when a joint is this far (rad) past the SDK's limits (:data:`SDK_JOINT_LIMITS`) while the robot stands
    or walks: a wrong zero, a broken encoder. A joint resting on its mechanical stop stays inside it: a dead calf
    folds to -2.83 rad in simulation, 0.11 past the SDK's -2.721, and the policy walks on. Not checked during the
    stand-up, which starts wherever the robot lies."""
    max_motor_temperature: float = 75.0
    """Damp when a motor is hotter than this (deg C)."""
    min_battery_soc: float = 10.0
    """Damp when the battery's state of charge is below this (%); a SOC of 0 counts as not reported (some Go1
    battery firmware reports 0) and is not checked."""


OVERHEAT_MODE = 0x08
"""A motor's reported working mode when it protects itself from heat (``MotorState.mode`` in Unitree's
unitree_legged_sdk ``comm.h``: servo 0x0A, damping 0x00, overheat 0x08): it no longer follows its command."""

JOINT_LOW = np.array([go1.JOINT_RANGE[j][0] for j in go1.JOINT_TYPES] * 4)
JOINT_HIGH = np.array([go1.JOINT_RANGE[j][1] for j in go1.JOINT_TYPES] * 4)
EFFORT = np.array(go1.per_joint(go1.EFFORT_LIMIT))
VELOCITY = np.array(go1.per_joint(go1.VELOCITY_LIMIT))


def clamp_targets(q_des: np.ndarray, q: np.ndarray, dq: np.ndarray, kp: np.ndarray, kd: np.ndarray,
                  limit: np.ndarray = EFFORT, margin: float = RANGE_MARGIN, sdk_limits: bool = True) -> np.ndarray:
    """``q_des`` within the joint ranges widened by ``margin`` and (``sdk_limits``) within the SDK's limits, then
    within the band where |Kp (q_des - q) - Kd dq| <= limit (a motor with Kp = 0 is left alone). Returns the clamped
    targets.

    With ``sdk_limits``, last: no target lies further past the SDK's limits (the robot's stops) than the joint itself.
    A joint turning fast near a limit shifts the band by Kd dq / Kp, and the band alone would put the target past
    the stop, ahead of the joint (a calf at -0.85 rad turning at +30 rad/s, asked for -1.8: -0.361, 0.48 past the
    SDK's -0.837), braking at exactly the effort limit now but pushing on toward the stop as the joint slows; it is
    held at the limit instead, and the driver saturates at the same braking torque. A joint already past its stop
    (a robot lying folded, its thigh at 4.03 rad against the SDK's 2.966) keeps the band's target between the stop
    and the joint (3.556): pulled back in within the torque budget, never pushed further out. Without
    ``sdk_limits`` (the targets of sim-to-sim, replayed step for step) the band comes last."""
    low, high = JOINT_LOW - margin, JOINT_HIGH + margin
    if sdk_limits:
        low, high = np.maximum(low, SDK_JOINT_LOW), np.minimum(high, SDK_JOINT_HIGH)
    out = np.clip(q_des, low, high)
    with np.errstate(divide="ignore", invalid="ignore"):
        edge = limit * (1.0 + BAND_MARGIN)
        lo = q + (-edge + kd * dq) / kp
        hi = q + (edge + kd * dq) / kp
    torque = kp * (out - q) - kd * dq
    out = np.where((kp > 0) & (torque > limit), hi, out)
    out = np.where((kp > 0) & (torque < -limit), lo, out)
    if sdk_limits:
        out = np.clip(out, np.minimum(low, q), np.maximum(high, q))
    return out


def tilt(quaternion: np.ndarray) -> float:
    """The angle (rad) between the trunk's up axis and the vertical, from the IMU's quaternion (w, x, y, z)."""
    w, x, y, z = quaternion
    up_z = 1.0 - 2.0 * (x * x + y * y)  # the z component of the body's z axis in the world
    return math.acos(max(-1.0, min(1.0, up_z)))


def check_state(dq: np.ndarray, quaternion: np.ndarray, cfg: SafetyCfg, q: np.ndarray | None = None,
                temperature: np.ndarray | None = None, soc: float | None = None,
                motor_mode: np.ndarray | None = None) -> str | None:
    """The reason to damp now, from one state (non-finite values, tilt, joint speed and, where given, a joint past
    the SDK's limits, a motor's temperature or its overheat mode (:data:`OVERHEAT_MODE`), the battery), or None."""
    if not (np.all(np.isfinite(dq)) and np.all(np.isfinite(quaternion))):
        return "non-finite state"
    if q is not None:
        past = np.maximum(SDK_JOINT_LOW - q[:12], q[:12] - SDK_JOINT_HIGH)
        if not np.all(np.isfinite(q[:12])):
            return "non-finite state"
        if past.max() > cfg.range_margin:
            j = int(np.argmax(past))
            return f"{go1.JOINT_NAMES[j]} at {q[j]:.2f} rad, {past[j]:.2f} past the SDK's limits"
    if temperature is not None and np.max(temperature[:12]) > cfg.max_motor_temperature:
        j = int(np.argmax(temperature[:12]))
        return f"{go1.JOINT_NAMES[j]} motor at {temperature[j]:.0f} C past {cfg.max_motor_temperature:.0f}"
    if motor_mode is not None and np.any(motor_mode[:12] == OVERHEAT_MODE):
        j = int(np.argmax(motor_mode[:12] == OVERHEAT_MODE))
        return f"{go1.JOINT_NAMES[j]} motor in overheat mode (0x{OVERHEAT_MODE:02X})"
    if soc is not None and 0.0 < soc < cfg.min_battery_soc:
        return f"battery at {soc:.0f} % below {cfg.min_battery_soc:.0f}"
    if tilt(quaternion) > cfg.max_tilt:
        return f"tilt {tilt(quaternion):.2f} rad past {cfg.max_tilt:.2f}"
    fast = np.abs(dq) > cfg.joint_speed_factor * VELOCITY
    if fast.any():
        j = int(np.argmax(np.abs(dq) / VELOCITY))
        return f"{go1.JOINT_NAMES[j]} at {abs(dq[j]):.1f} rad/s past {cfg.joint_speed_factor * VELOCITY[j]:.1f}"
    return None
