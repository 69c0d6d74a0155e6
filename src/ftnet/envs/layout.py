"""Where each quantity sits in the observations (the layout of :mod:`ftnet.envs.observations`), and o_t from its
physical parts: the one definition of o_t, shared by the env, sim-to-sim and a deployment, read by the faults
(encoder faults corrupt o_t's joint entries) and the mirror augmentation. :func:`compose_policy_obs` takes torch
tensors or numpy arrays alike (a deployment on the robot's computer has numpy alone); the noise needs torch.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

try:
    import torch
except ImportError:  # the robot's runtime: numpy alone (docs/deploy.md)
    torch = None

if TYPE_CHECKING:
    from ftnet.config import ObservationsCfg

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
    copied to the device on every step. numpy arrays (float32) give the same numbers as torch's CPU tensors."""
    numpy = isinstance(base_ang_vel, np.ndarray)
    parts = [
        base_ang_vel * cfg.ang_vel_scale,
        projected_gravity,
        commands * command_scale,
        (dof_pos - default_dof_pos) * cfg.dof_pos_scale,
        dof_vel * cfg.dof_vel_scale,
        last_actions,
        foot_contact.astype(np.float32) if numpy else foot_contact.float(),
    ]
    return np.concatenate(parts, axis=-1) if numpy else torch.cat(parts, dim=-1)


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
