"""Observation groups of the Go1 env.

``"policy"``: the paper's o_t in R^49 (Sec. III-A), in this order and with these scales
(:class:`ftnet.config.ObservationsCfg`):

==========  =====  =========================================================  =========  ==========
slice       size   quantity                                                   scale      noise (x scale)
==========  =====  =========================================================  =========  ==========
0:3         3      base angular velocity omega_t (base frame)                 0.25       0.2
3:6         3      projected gravity g_t (unit vector, base frame)            1          0.05
6:9         3      velocity command (v_x, v_y, omega_z)                       2, 2, 0.25 0
9:21        12     joint positions q_t - q_default                            1          0.01
21:33       12     joint velocities qdot_t                                    0.05       1.5
33:45       12     last actions a_{t-1}                                       1          0
45:49       4      foot contact booleans c_t (normal force > threshold)       1          0
==========  =====  =========================================================  =========  ==========

``"critic"`` (privileged, noise free): o_t, then base linear velocity (base frame, x2.0), foot normal contact
forces (x0.01, N) and the trunk height above the ground (m): 49 + 3 + 4 + 1 = 57 values.

``"history"`` (when ``ObservationsCfg.history_length`` = N > 0): (N, 49), the noisy o_{t-1} ... o_{t-N}, row 0
the most recent, the input of the adaptor E_phi (Eq. 10).

``"privileged"`` (when ``ObservationsCfg.privileged``): mu of Sec. III-A, 211 values: motor strengths in force
(12, alpha at a failed joint), rigid-body properties (12, :mod:`ftnet.randomization`), height map (187 heights
relative to the base, m, :mod:`ftnet.terrain`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from ftnet.config import ObservationsCfg

if TYPE_CHECKING:
    from ftnet.env import Go1Env

POLICY_DIM = 49
CRITIC_DIM = POLICY_DIM + 3 + 4 + 1
PRIVILEGED_DIM = 12 + 12 + 187
PRIVILEGED_SLICES = {"motor_strength": slice(0, 12), "rigid_body": slice(12, 24), "height_map": slice(24, 211)}
POLICY_SLICES = {
    "base_ang_vel": slice(0, 3),
    "projected_gravity": slice(3, 6),
    "commands": slice(6, 9),
    "joint_pos": slice(9, 21),
    "joint_vel": slice(21, 33),
    "last_actions": slice(33, 45),
    "contacts": slice(45, 49),
}
"""Where each quantity sits in o_t."""


def compose_policy_obs(
    cfg: ObservationsCfg,
    base_ang_vel: torch.Tensor,
    projected_gravity: torch.Tensor,
    commands: torch.Tensor,
    dof_pos: torch.Tensor,
    dof_vel: torch.Tensor,
    last_actions: torch.Tensor,
    foot_contact: torch.Tensor,
    default_dof_pos: torch.Tensor,
    command_scale: torch.Tensor,
) -> torch.Tensor:
    """o_t (B, 49) from its physical parts (base frame; absolute joint positions), scaled, before noise: the one
    definition of o_t, used by the env and by the sim-to-sim runner. ``command_scale`` is
    (lin_vel_scale, lin_vel_scale, ang_vel_scale), passed in (as ``default_dof_pos``) so that no constant is
    copied to the device on every step."""
    return torch.cat(
        [
            base_ang_vel * cfg.ang_vel_scale,
            projected_gravity,
            commands * command_scale,
            (dof_pos - default_dof_pos) * cfg.dof_pos_scale,
            dof_vel * cfg.dof_vel_scale,
            last_actions,
            foot_contact.float(),
        ],
        dim=-1,
    )


def policy_obs(env: Go1Env) -> torch.Tensor:
    """o_t (num_envs, 49) of the env, scaled, before noise."""
    return compose_policy_obs(env.cfg.observations, env.base_ang_vel, env.projected_gravity, env.commands,
                              env.dof_pos, env.dof_vel, env.actions, env.foot_contact, env.default_dof_pos,
                              env.command_scale)


def critic_obs(env: Go1Env, o_t: torch.Tensor) -> torch.Tensor:
    """The privileged critic group (num_envs, 57)."""
    c = env.cfg.observations
    return torch.cat(
        [
            o_t,
            env.base_lin_vel * c.lin_vel_scale,
            env.foot_force * c.contact_force_scale,
            env.base_height.unsqueeze(-1),
        ],
        dim=-1,
    )


def privileged_obs(env: Go1Env) -> torch.Tensor:
    """mu (num_envs, 211)."""
    return torch.cat([env.motor_strength, env.rigid_body.params, env.height_map], dim=-1)


def noise_scale_vector(cfg: ObservationsCfg, device: torch.device) -> torch.Tensor:
    """Per-entry amplitude of the uniform noise added to o_t (zero where no noise is added)."""
    v = torch.zeros(POLICY_DIM, device=device)
    if not cfg.add_noise:
        return v
    s = POLICY_SLICES
    v[s["base_ang_vel"]] = cfg.ang_vel_noise * cfg.ang_vel_scale
    v[s["projected_gravity"]] = cfg.gravity_noise
    v[s["joint_pos"]] = cfg.dof_pos_noise * cfg.dof_pos_scale
    v[s["joint_vel"]] = cfg.dof_vel_noise * cfg.dof_vel_scale
    return v * cfg.noise_level
