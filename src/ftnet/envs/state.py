"""What reward terms and observation groups read of an env: its state buffers, as a :class:`typing.Protocol` that
:class:`ftnet.envs.env.Go1Env` satisfies (so :mod:`ftnet.envs.rewards` and :mod:`ftnet.envs.observations` depend
on this interface, not on the env that calls them).

Every tensor is (num_envs, ...), in the base frame unless it says world. Body and geom positions (``com``,
``foot_pos``) and the touch sensors come from the last physics substep's forward pass, i.e. one substep (5 ms) before
qpos and qvel, which the observations use directly. In a world just reset, ``com`` and ``foot_pos`` are those of its
new state (a kinematics pass), ``com_vel`` the new state's COM velocity, ``com_acc`` 0 and the touch sensors cleared.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import torch

if TYPE_CHECKING:
    from ftnet.config import EnvCfg
    from ftnet.envs.randomization import RigidBodyRandomizer
    from ftnet.envs.terrain import Terrain


class EnvState(Protocol):
    cfg: EnvCfg
    dt: float
    """Policy step (s)."""
    terrain: Terrain
    rigid_body: RigidBodyRandomizer
    """Its ``params`` (num_envs, 12): the rigid-body part of mu."""

    base_pos: torch.Tensor
    """(3, world)"""
    base_quat: torch.Tensor
    """(4, body to world, MuJoCo's w x y z)"""
    base_lin_vel: torch.Tensor
    base_ang_vel: torch.Tensor
    projected_gravity: torch.Tensor
    """(3) the unit gravity vector"""
    base_height: torch.Tensor
    """() above the ground under the base"""
    dof_pos: torch.Tensor
    dof_vel: torch.Tensor
    last_dof_vel: torch.Tensor
    default_dof_pos: torch.Tensor
    """(12,) q_default"""
    front_joints: torch.Tensor
    rear_joints: torch.Tensor
    """(6,) joint indices of the front and rear legs"""
    actions: torch.Tensor
    last_actions: torch.Tensor
    commands: torch.Tensor
    """(3) v_x, v_y, omega_z"""
    command_scale: torch.Tensor
    """(3,) the observation's scales of the commands"""
    foot_force: torch.Tensor
    """(4, N) touch sensors' normal forces"""
    foot_contact: torch.Tensor
    """(4, bool) force above the contact threshold"""
    feet_air_time: torch.Tensor
    feet_first_contact: torch.Tensor
    feet_air_time_at_touchdown: torch.Tensor
    feet_contact_time: torch.Tensor
    """(4, s) the current swing and stance"""
    feet_last_air_time: torch.Tensor
    feet_last_contact_time: torch.Tensor
    """(4, s) the last finished swing and stance"""
    com: torch.Tensor
    """(3, world) whole-robot centre of mass"""
    com_vel: torch.Tensor
    com_acc: torch.Tensor
    """(3, world) finite differences of ``com`` over a policy step"""
    foot_pos: torch.Tensor
    """(4, 3, world) the feet's contact points"""
    cop: torch.Tensor
    """(3, world) the centre of pressure, Eq. 2"""
    height_map: torch.Tensor
    """(187) terrain heights around the base minus the base height"""

    @property
    def motor_strength(self) -> torch.Tensor:
        """(12) alpha in force at each motor (1 without faults)"""

    @property
    def fault_active(self) -> torch.Tensor:
        """(bool) a motor fault is in force"""
