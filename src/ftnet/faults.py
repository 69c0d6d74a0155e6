"""Motor faults (paper Sec. III-B): the failure coefficient alpha, its sampling (Eq. 8), its onset at any moment of
an episode, and constraint C on weak calf joints (Eq. 9).

Eq. 7: tau' = alpha tau = alpha Kp (q_d - q) - alpha Kd qdot. Each world's actuator gains are the model's times the
motor strengths in force (per-world ``actuator_gainprm`` / ``actuator_biasprm`` in mujoco_warp, written in place, so
the captured physics graph applies them); the effort limit is scaled too, so tau' = alpha clip(tau) exactly.
alpha = 0 gives exactly zero motor torque.

Eq. 8: alpha ~ p F_s + (1 - p) F_m with p ~ Bernoulli(p_s), F_s = U(0, s_thres), F_m = U(s_thres, 1),
s_thres = 0.1, p_s = 3 s_thres = 0.3; the failed joint J_f ~ U{1..12}; the other 11 strengths ~ U[0.9, 1.1].

Eq. 9 (constraint C): a calf joint with strength below s_thres cannot fold past L = 2.1 rad: in ftnet's sign
convention its range becomes [-L, q_upper], applied as a per-world joint limit (``jnt_range``), i.e. physically.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import torch
import warp as wp

from ftnet import go1

NEVER = 1 << 40
"""Onset step of a fault that never happens."""


@dataclass(frozen=True, kw_only=True)
class FaultCfg:
    """Motor-failure model of Sec. III-B."""

    enabled: bool = False
    """Sample a motor fault for every episode (go1_ft); off for fault-free tasks."""
    s_thres: float = 0.1
    """Severe-failure threshold s_thres: F_s = U(0, s_thres), F_m = U(s_thres, 1)."""
    p_s: float = 0.3
    """Bernoulli weight of the severe branch; p_s / s_thres = 3 as in the paper."""
    strength_range: tuple[float, float] = (0.9, 1.1)
    """Strengths of the 11 healthy motors (sim-to-real randomisation)."""
    calf_limit: float = 2.1
    """L of Eq. 9 (rad): a calf weaker than s_thres stays in [-L, q_upper]."""
    share_at_start: float = 0.3
    """Share of episodes whose fault is present from t = 0."""
    share_no_fault: float = 0.2
    """Share of episodes with no fault at all (normal locomotion); the rest fail at a time U(0, episode length)."""


def sample_faults(
    n: int, cfg: FaultCfg | None = None, generator: torch.Generator | None = None, device: str | torch.device = "cpu"
) -> tuple[torch.Tensor, torch.Tensor]:
    """Draw ``n`` faults by Eq. 8.

    Returns:
        strength (n, 12): alpha at the failed joint, U[0.9, 1.1] at the others.
        joint (n,): index of the failed joint J_f (ftnet joint order), uniform over the 12.
    """
    cfg = cfg or FaultCfg()
    kw = dict(device=device, generator=generator)
    lo, hi = cfg.strength_range
    strength = lo + (hi - lo) * torch.rand(n, go1.NUM_JOINTS, **kw)
    severe = torch.rand(n, **kw) < cfg.p_s
    u = torch.rand(n, **kw)
    alpha = torch.where(severe, u * cfg.s_thres, cfg.s_thres + u * (1.0 - cfg.s_thres))
    joint = torch.randint(0, go1.NUM_JOINTS, (n,), **kw)
    strength.scatter_(1, joint.unsqueeze(1), alpha.unsqueeze(1))
    return strength, joint


@dataclass(frozen=True)
class FaultSpec:
    """One scripted fault: ``joint`` gets strength ``alpha`` from ``onset_s`` seconds on."""

    joint: int
    alpha: float
    onset_s: float = 0.0


_SPEC = re.compile(r"^(?P<joint>[A-Za-z]{2}_[a-z]+)=(?P<alpha>[^@]+)(@(?P<t>.+))?$")


def parse_fault_spec(text: str) -> FaultSpec:
    """Parse ``JOINT=ALPHA[@ONSET_S]``, e.g. ``FR_calf=0.0@2.5``; raises ValueError naming the problem."""
    m = _SPEC.match(text.strip())
    if not m:
        raise ValueError(f"malformed fault {text!r}: expected JOINT=ALPHA[@SECONDS], e.g. FR_calf=0.0@2.5")
    name = m.group("joint")
    if name not in go1.JOINT_NAMES:
        raise ValueError(f"unknown joint {name!r} in fault {text!r}; joints: {', '.join(go1.JOINT_NAMES)}")
    try:
        alpha = float(m.group("alpha"))
        onset = float(m.group("t")) if m.group("t") is not None else 0.0
    except ValueError:
        raise ValueError(f"malformed number in fault {text!r}: expected JOINT=ALPHA[@SECONDS]") from None
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must be in [0, 1] in fault {text!r}, got {alpha}")
    if onset < 0.0:
        raise ValueError(f"onset time must not be negative in fault {text!r}, got {onset}")
    return FaultSpec(go1.JOINT_NAMES.index(name), alpha, onset)


class MotorFaults:
    """Per-world motor strengths and their onset, written into the simulator's per-world actuator gains.

    State (num_envs, 12): ``healthy`` strengths (before any fault), ``fault_alpha`` and ``fault_onset`` (policy
    step at which each joint's fault starts, NEVER if none); ``strength`` is what is in force now (part of mu).
    """

    BATCHED_FIELDS = ("actuator_gainprm", "actuator_biasprm", "actuator_forcerange", "jnt_range")
    """Model fields that must be per world (``put_model(batch_sizes=...)``)."""

    def __init__(self, cfg: FaultCfg, sim, max_episode_length: int, dt: float, generator: torch.Generator) -> None:
        self.cfg = cfg
        self.num_envs = sim.num_envs
        self.device = sim.device
        self.dt = dt
        self.max_episode_length = max_episode_length
        self.generator = generator
        m = sim.m
        self._gain = wp.to_torch(m.actuator_gainprm)  # (N, nu, 10)
        self._bias = wp.to_torch(m.actuator_biasprm)
        self._forcerange = wp.to_torch(m.actuator_forcerange)  # (N, nu, 2)
        self._jnt_range = wp.to_torch(m.jnt_range)  # (N, njnt, 2)
        for name, t in zip(self.BATCHED_FIELDS, (self._gain, self._bias, self._forcerange, self._jnt_range)):
            if t.shape[0] != self.num_envs:
                raise ValueError(f"{name} must be batched per world (put_model batch_sizes) for motor faults")
        self._kp = self._gain[0, :, 0].clone()
        self._kd = -self._bias[0, :, 2].clone()
        self._limit = self._forcerange[0, :, 1].clone()
        mjm = sim.mjm
        self._calf_jnt = torch.tensor([mjm.joint(f"{go1.JOINT_NAMES[j]}_joint").id for j in go1.CALF_JOINTS],
                                      device=self.device)
        self._calf_cols = torch.tensor(go1.CALF_JOINTS, device=self.device)
        self._calf_lower = self._jnt_range[0, self._calf_jnt, 0].clone()
        self._joint_ids = torch.arange(go1.NUM_JOINTS, device=self.device)

        n = self.num_envs
        self.healthy = torch.ones(n, go1.NUM_JOINTS, device=self.device)
        self.fault_alpha = torch.ones(n, go1.NUM_JOINTS, device=self.device)
        self.fault_onset = torch.full((n, go1.NUM_JOINTS), NEVER, dtype=torch.long, device=self.device)
        self.strength = self.healthy.clone()
        self.fault_active = torch.zeros(n, dtype=torch.bool, device=self.device)
        self.scripted = False

    def resample(self, mask: torch.Tensor) -> None:
        """New fault (Eq. 8) and onset for the worlds in ``mask`` (scripted faults are kept)."""
        if self.scripted:
            return
        n, c = self.num_envs, self.cfg
        strength, joint = sample_faults(n, c, self.generator, self.device)
        onehot = joint.unsqueeze(1) == self._joint_ids  # (one_hot would check its range on the host)
        healthy = torch.where(onehot, c.strength_range[0] + (c.strength_range[1] - c.strength_range[0]) * torch.rand(
            n, go1.NUM_JOINTS, device=self.device, generator=self.generator), strength)
        u = torch.rand(n, device=self.device, generator=self.generator)
        t = torch.randint(0, self.max_episode_length, (n,), device=self.device, generator=self.generator)
        onset = torch.where(u < c.share_at_start, 0, torch.where(u < c.share_at_start + c.share_no_fault, NEVER, t))
        m1 = mask.unsqueeze(1)
        self.healthy = torch.where(m1, healthy, self.healthy)
        self.fault_alpha = torch.where(m1, strength, self.fault_alpha)
        self.fault_onset = torch.where(m1 & onehot, onset.unsqueeze(1), torch.where(m1, NEVER, self.fault_onset))

    def set_scripted(self, specs: list[FaultSpec]) -> None:
        """Every world: healthy strengths 1 and the given faults (play and evaluation), kept over resets."""
        alpha = torch.ones_like(self.fault_alpha)
        onset = torch.full_like(self.fault_onset, NEVER)
        for s in specs:
            alpha[:, s.joint] = s.alpha
            onset[:, s.joint] = int(round(s.onset_s / self.dt))
        self.set_scripted_per_world(alpha, onset)

    def set_scripted_per_world(self, alpha: torch.Tensor, onset_steps: torch.Tensor) -> None:
        """Per-world scripted faults (evaluation): strengths ``alpha`` (N, 12) from policy step ``onset_steps``
        (N, 12) on (NEVER: healthy), healthy strengths 1, kept over resets."""
        self.scripted = True
        self.healthy.fill_(1.0)
        self.fault_alpha.copy_(alpha)
        self.fault_onset.copy_(onset_steps)

    def apply(self, episode_length_buf: torch.Tensor) -> None:
        """Strengths in force at this policy step, written into the per-world gains and joint limits (Eq. 7, 9)."""
        active = episode_length_buf.unsqueeze(1) >= self.fault_onset
        self.strength = torch.where(active, self.fault_alpha, self.healthy)
        self.fault_active = (active & (self.fault_onset < NEVER)).any(dim=1)
        s = self.strength
        self._gain[:, :, 0] = s * self._kp
        self._bias[:, :, 1] = -s * self._kp
        self._bias[:, :, 2] = -s * self._kd
        self._forcerange[:, :, 0] = -s * self._limit
        self._forcerange[:, :, 1] = s * self._limit
        weak = s[:, self._calf_cols] < self.cfg.s_thres
        lower = torch.where(weak, torch.full_like(s[:, self._calf_cols], -self.cfg.calf_limit), self._calf_lower)
        self._jnt_range[:, self._calf_jnt, 0] = lower
