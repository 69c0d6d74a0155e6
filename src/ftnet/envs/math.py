"""Batched quaternion helpers (MuJoCo convention: q = (w, x, y, z), body-to-world). The rotations take torch
tensors or numpy arrays alike (a deployment without torch computes o_t's projected gravity with the same
arithmetic); the rest need torch."""

from __future__ import annotations

import numpy as np

try:
    import torch
except ImportError:  # the robot's runtime: numpy alone (docs/deploy.md)
    torch = None


def _cross(a, b):
    """a x b along the last axis, for torch tensors or numpy arrays."""
    if isinstance(a, np.ndarray):
        return np.cross(a, b)
    return torch.cross(a, b, dim=-1)


def quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate vectors v (B, 3) from the body frame to the world frame by unit quaternions q (B, 4)."""
    w, u = q[:, :1], q[:, 1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def quat_rotate_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate world-frame vectors v (B, 3) into the body frame of q (B, 4)."""
    w, u = q[:, :1], -q[:, 1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def yaw_quat(yaw: torch.Tensor) -> torch.Tensor:
    """Quaternions (B, 4) of a rotation by yaw (B,) about the world z axis."""
    half = 0.5 * yaw
    zeros = torch.zeros_like(half)
    return torch.stack([torch.cos(half), zeros, zeros, torch.sin(half)], dim=-1)


def quat_yaw(q: torch.Tensor) -> torch.Tensor:
    """Heading (B,) of quaternions q (B, 4)."""
    w, x, y, z = q.unbind(-1)
    return torch.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def wrap_to_pi(a: torch.Tensor) -> torch.Tensor:
    """Angles wrapped into [-pi, pi)."""
    return torch.remainder(a + torch.pi, 2.0 * torch.pi) - torch.pi


def heading_command(yaw: torch.Tensor, gain: float, target: torch.Tensor | float = 0.0,
                    limit: float = 1.0) -> torch.Tensor:
    """Yaw-rate command (B,) that turns heading ``yaw`` (B,) towards ``target``: clip(gain * wrap(target - yaw),
    -limit, limit), legged_gym's heading command (its gain 0.5, limit 1 rad/s)."""
    return torch.clamp(gain * wrap_to_pi(target - yaw), -limit, limit)
