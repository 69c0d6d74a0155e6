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
(12, alpha at a failed joint), rigid-body properties (12, :mod:`ftnet.envs.randomization`), height map (187 heights
relative to the base, m, :mod:`ftnet.envs.terrain`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from ftnet.envs.layout import compose_policy_obs

if TYPE_CHECKING:
    from ftnet.envs.state import EnvState


def policy_obs(env: EnvState) -> torch.Tensor:
    """o_t (num_envs, 49) of the env, scaled, before noise."""
    return compose_policy_obs(env.cfg.observations, env.base_ang_vel, env.projected_gravity, env.commands,
                              env.dof_pos, env.dof_vel, env.actions, env.foot_contact, env.default_dof_pos,
                              env.command_scale)


def critic_obs(env: EnvState, o_t: torch.Tensor) -> torch.Tensor:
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


def privileged_obs(env: EnvState) -> torch.Tensor:
    """mu (num_envs, 211)."""
    return torch.cat([env.motor_strength, env.rigid_body.params, env.height_map], dim=-1)
