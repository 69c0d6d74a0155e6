"""Which feet a policy walks on: duty factors, feet in use and the share of robots walking with a foot held up.

The paper's central claim is a policy that walks on four feet and, after a complete motor failure, on three
(Fig. 1, Fig. 7). A policy can earn its reward on three feet while healthy; these counters make that visible
during training (TensorBoard ``Gait/*``) and in evaluation (``python -m ftnet.eval``'s ``gait``).

Definitions (one per policy step, healthy-and-walking steps only: no motor fault in force and a planar command of
at least ``GaitCfg.min_command`` m/s; standing is not a gait):

* duty factor of foot f: the share of those steps with f's touch sensor above the contact threshold;
* a foot is *in use* when its duty factor is at least ``GaitCfg.min_duty`` (0.25: a trot has 0.5, a foot held
  up about 0);
* ``lifted_foot_share``: among episodes with at least ``GaitCfg.min_steps`` such steps, the share in which some
  foot was not in use;
* ``foot_x_<leg>``, ``foot_y_<leg>``: the mean position (m) of foot f's contact point relative to the COM's ground
  projection, in the heading frame (x forward, y left), over those steps with f in contact: where the loaded feet
  stand. A four-foot trot puts the front feet about 0.15 m ahead of the COM; a base narrowed under the COM (what
  theta_ddot^2 rewards, issue 49) brings them to a few cm.

Duty factors do not tell a walk, a trot and a pronk apart (a pronk keeps every foot down a third of the time). The
gait *pattern*, per step over the same steps (:func:`pattern_flags`):

* ``airborne_share``: no foot in contact (flight);
* ``in_phase_share``: all four feet in the same state, all down or all up (a pronk: about 1; a trot or a walk: a
  few %, from the moments around a footfall);
* ``diagonal_share``: exactly one diagonal pair down, FR + RL or FL + RR (a trot: most steps; a walk or a pronk: 0).

After a complete failure a robot walks *on three feet* (:func:`on_three_feet`) when, over the walk after it has
recovered, the failed leg's foot is not in use and the other three are (the evaluation's ``after_failure``).

A gait is *natural* (:func:`is_natural`, issue 54's line for #32's targets at 0.35 m/s) when it is airborne on
fewer than ``GaitCfg.max_airborne`` (5 %) of its steps and in phase on at most ``GaitCfg.max_in_phase`` (20 %):
what a Go1 walking or trotting at 0.35 m/s does, and what a pronk or a bound does not. The evaluation judges a gait
only where the robot walks (``walks``: a mean forward speed of at least ``GaitCfg.min_speed_share`` of the command):
a robot that stands or sits has a contact pattern but no gait, natural or not.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from ftnet import go1
from ftnet.envs.math import quat_yaw


@dataclass(frozen=True, kw_only=True)
class GaitCfg:
    """Thresholds of the gait measurements."""

    min_duty: float = 0.25
    """A foot whose duty factor is below this is counted as held up (not in use)."""
    min_command: float = 0.1
    """Planar command (m/s) from which a step counts as walking."""
    min_steps: int = 50
    """Healthy walking steps (1 s at 50 Hz) an episode needs for ``lifted_foot_share``."""
    max_airborne: float = 0.05
    """A natural gait at 0.35 m/s is airborne on fewer than this share of its steps."""
    max_in_phase: float = 0.20
    """A natural gait at 0.35 m/s has all four feet in the same state on at most this share of its steps."""
    min_speed_share: float = 0.25
    """A robot walks (and its gait is judged) when its mean forward speed is at least this share of the command."""


PATTERNS = ("airborne", "in_phase", "diagonal")
"""The gait-pattern flags of :func:`pattern_flags`, in order."""

DIAGONALS = ((0, 3), (1, 2))
"""The diagonal pairs in :data:`ftnet.go1.LEGS` order: FR + RL, FL + RR."""


LOG_KEYS = (tuple(f"Gait/duty_{leg}" for leg in go1.LEGS) + ("Gait/lifted_foot_share",)
            + tuple(f"Gait/foot_{axis}_{leg}" for axis in "xy" for leg in go1.LEGS)
            + tuple(f"Gait/{p}_share" for p in PATTERNS))
"""What :meth:`GaitCounter.finished` returns, in order (TensorBoard tags)."""


def foot_offsets(foot_pos: torch.Tensor, com: torch.Tensor, base_quat: torch.Tensor) -> torch.Tensor:
    """Each foot's position relative to the COM's ground projection in the heading frame (x forward, y left),
    (N, 4, 2): ``foot_pos`` (N, 4, 3) and ``com`` (N, 3) in the world frame, the heading from ``base_quat`` (N, 4)."""
    yaw = quat_yaw(base_quat).unsqueeze(1)
    rel = foot_pos[..., :2] - com[:, None, :2]
    c, s = torch.cos(yaw), torch.sin(yaw)
    return torch.stack([c * rel[..., 0] + s * rel[..., 1], -s * rel[..., 0] + c * rel[..., 1]], dim=-1)


def pattern_flags(foot_contact: torch.Tensor) -> torch.Tensor:
    """The gait-pattern flags of one step, (..., 3) float in :data:`PATTERNS` order, from ``foot_contact`` (..., 4)
    bool in :data:`ftnet.go1.LEGS` order: no foot down; all four feet in the same state; exactly one diagonal
    pair down (its two feet down, the other two up)."""
    c = foot_contact.bool()
    n = c.sum(dim=-1)
    pairs = [c[..., i] & c[..., j] for i, j in DIAGONALS]
    diagonal = (n == 2) & (pairs[0] | pairs[1])
    return torch.stack([n == 0, (n == 0) | (n == 4), diagonal], dim=-1).float()


def is_natural(airborne_share, in_phase_share, cfg: GaitCfg = GaitCfg()):
    """Whether a gait with these pattern shares (floats or tensors) is natural: airborne below ``max_airborne``
    and in phase at most ``max_in_phase`` (the module docstring)."""
    return (airborne_share < cfg.max_airborne) & (in_phase_share <= cfg.max_in_phase)


def feet_in_use(duty: torch.Tensor, min_duty: float = GaitCfg.min_duty) -> torch.Tensor:
    """Number of feet with a duty factor of at least ``min_duty``; ``duty`` (..., 4) -> (...)."""
    return (duty >= min_duty).sum(dim=-1)


def on_three_feet(duty: torch.Tensor, failed: torch.Tensor, min_duty: float = GaitCfg.min_duty) -> torch.Tensor:
    """Whether each robot walks on the three intact feet after a leg's failure (the paper's "walks with the
    remaining three legs", Sec. IV-B, Fig. 7): the failed leg's foot not in use (duty factor below ``min_duty``)
    and each of the other three in use. ``duty`` (N, 4) in :data:`ftnet.go1.LEGS` order, ``failed`` (N,) the failed
    leg's index; -> (N,) bool. A leg dragged along on its limp calf is in use, and is not three feet."""
    held_up = torch.nn.functional.one_hot(failed.long(), 4).bool()
    return ((duty >= min_duty) != held_up).all(dim=-1)


class GaitCounter:
    """Per-world counters over the current episode, on the device (no host synchronisation)."""

    def __init__(self, num_envs: int, device: torch.device, cfg: GaitCfg = GaitCfg()) -> None:
        self.cfg = cfg
        self.contact_steps = torch.zeros(num_envs, 4, device=device)
        """Healthy walking steps with each foot in contact, this episode."""
        self.steps = torch.zeros(num_envs, device=device)
        """Healthy walking steps, this episode."""
        self.offset_sums = torch.zeros(num_envs, 4, 2, device=device)
        """Sum of each foot's offset from the COM (:func:`foot_offsets`) over those of them with the foot in contact."""
        self.pattern_steps = torch.zeros(num_envs, len(PATTERNS), device=device)
        """Healthy walking steps with each :func:`pattern_flags` flag set, this episode."""
        self._means = torch.zeros(len(LOG_KEYS), device=device)

    def update(self, foot_contact: torch.Tensor, commands: torch.Tensor, fault_active: torch.Tensor,
               offsets: torch.Tensor) -> None:
        """Count one policy step: ``foot_contact`` (N, 4) bool, ``commands`` (N, 3), ``fault_active`` (N,) bool,
        ``offsets`` (N, 4, 2), the feet's :func:`foot_offsets`."""
        walking = (~fault_active & (torch.linalg.norm(commands[:, :2], dim=1) >= self.cfg.min_command)).float()
        counted = foot_contact.float() * walking.unsqueeze(1)
        self.contact_steps += counted
        self.offset_sums += offsets * counted.unsqueeze(-1)
        self.pattern_steps += pattern_flags(foot_contact) * walking.unsqueeze(1)
        self.steps += walking

    def duty(self) -> torch.Tensor:
        """Duty factor of each foot over this episode's healthy walking steps (N, 4); 0 without such steps."""
        return self.contact_steps / self.steps.clamp(min=1.0).unsqueeze(1)

    def finished(self, dones: torch.Tensor) -> torch.Tensor:
        """The ``LOG_KEYS`` values over the episodes ending now (``dones`` (N,) bool): the duty factors pooled over
        their healthy walking steps, the share of them (with at least ``min_steps``) walking on fewer than four
        feet, each foot's offset from the COM pooled over its loaded steps, and the gait-pattern shares pooled over
        the healthy walking steps. Where no such episode ends (for an offset: no such step of that foot), the
        previous values are kept."""
        d = dones.float()
        steps = (self.steps * d).sum()
        duty = (self.contact_steps * d.unsqueeze(1)).sum(dim=0) / steps.clamp(min=1.0)
        long_enough = dones & (self.steps >= self.cfg.min_steps)
        n_long = long_enough.sum()
        lifted = (feet_in_use(self.duty(), self.cfg.min_duty) < 4) & long_enough
        share = lifted.sum() / n_long.clamp(min=1)
        duty = torch.where(steps > 0, duty, self._means[:4])
        share = torch.where(n_long > 0, share, self._means[4])
        loaded = (self.contact_steps * d.unsqueeze(1)).sum(dim=0)  # (4,)
        offset = (self.offset_sums * d.view(-1, 1, 1)).sum(dim=0) / loaded.clamp(min=1.0).unsqueeze(-1)  # (4, 2)
        offset = torch.where(loaded.unsqueeze(-1) > 0, offset, self._means[5:13].view(2, 4).T).T.reshape(-1)
        pattern = (self.pattern_steps * d.unsqueeze(1)).sum(dim=0) / steps.clamp(min=1.0)
        pattern = torch.where(steps > 0, pattern, self._means[13:])
        self._means = torch.cat([duty, share.unsqueeze(0), offset, pattern])
        return self._means

    def reset(self, mask: torch.Tensor) -> None:
        """Start new episodes in the worlds of ``mask`` (N,) bool."""
        self.contact_steps *= ~mask.unsqueeze(1)
        self.offset_sums *= ~mask.view(-1, 1, 1)
        self.pattern_steps *= ~mask.unsqueeze(1)
        self.steps *= ~mask
