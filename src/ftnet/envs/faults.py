"""Faults of a motor unit: the paper's weak motor (Sec. III-B: the failure coefficient alpha, its sampling by
Eq. 8, its onset at any moment of an episode, constraint C of Eq. 9) and, beyond the paper, locked joints,
intermittent motors and encoder faults, on any set of joints (docs/faults.md).

Eq. 7: tau' = alpha tau = alpha Kp (q_d - q) - alpha Kd qdot. Each world's actuator gains are the model's times the
motor strengths in force (per-world ``actuator_gainprm`` / ``actuator_biasprm`` in mujoco_warp, written in place, so
the captured physics graph applies them); the effort limit is scaled too, so tau' = alpha clip(tau) exactly.
alpha = 0 gives exactly zero motor torque.

Eq. 8: alpha ~ p F_s + (1 - p) F_m with p ~ Bernoulli(p_s), F_s = U(0, s_thres), F_m = U(s_thres, 1),
s_thres = 0.1, p_s = 3 s_thres = 0.3; the failed joint J_f ~ U{1..12}; the other 11 strengths ~ U[0.9, 1.1].

Eq. 9 (constraint C): a calf joint with strength below s_thres cannot fold past L = 2.1 rad: in ftnet's sign
convention its range becomes [-L, q_upper], applied as a per-world joint limit (``jnt_range``), i.e. physically.

Not in the paper, each a ``kind`` of :class:`FaultSpec`, from its onset on:

* ``lock``, a jammed gearbox: the joint is held at its angle at the onset by its joint range, narrowed to
  q_onset +- ``FaultCfg.lock_tolerance`` with a stiffer limit (``lock_solref``, ``lock_solimp``: MuJoCo's default
  soft limit let a loaded calf drift 0.03 rad, this one 0.014 rad at most, median 0.002, docs/faults.md); the motor
  delivers no torque (its strength, also in mu, is 0).
* ``intermittent``, a loose connector: the strength is alpha (0 from the command line: cut out) for ``value``
  seconds, then healthy for ``value`` seconds, and so on; ``intermittent_random`` switches at random instead, each
  policy step with probability dt / ``value`` (mean dwell ``value`` seconds), starting cut out.
* encoder faults (``enc_stuck``, ``enc_bias``, ``enc_noise``) change only that joint's reading in the policy's
  observation o_t (and so E_phi's history); the physics, the rewards, the critic and mu see the true state. Stuck:
  the position reads its value at the onset and the velocity 0; bias: the position reads ``value`` rad more; noise:
  Gaussian noise of standard deviation ``value`` rad on the position, drawn each step.

:class:`FaultState` holds each world's faults and evaluates them at a policy step, on any device and without the
simulator (the env and :mod:`ftnet.evaluation.sim2sim` both use it); :class:`MotorFaults` samples them for training and
writes them into mujoco_warp's per-world model fields.
"""

from __future__ import annotations

import torch

from ftnet.config import SAMPLED_KINDS, FaultCfg
from ftnet import go1
from ftnet.envs.fault_specs import (ENCODER_KINDS, FAULT_SYNTAX, KINDS, LEG_JOINTS, MOTOR_KINDS,  # noqa: F401
                                    FaultSpec, fault_label, parse_fault, parse_faults)
from ftnet.envs.layout import POLICY_SLICES

NEVER = 1 << 40
"""Onset step of a fault that never happens."""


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
    alpha = _eq8_alpha(n, cfg, generator, device)
    joint = torch.randint(0, go1.NUM_JOINTS, (n,), **kw)
    strength.scatter_(1, joint.unsqueeze(1), alpha.unsqueeze(1))
    return strength, joint


def _eq8_alpha(n: int, cfg: FaultCfg, generator, device) -> torch.Tensor:
    """alpha (n,) by Eq. 8: U(0, s_thres) with probability p_s, else U(s_thres, 1)."""
    severe = torch.rand(n, device=device, generator=generator) < cfg.p_s
    u = torch.rand(n, device=device, generator=generator)
    return torch.where(severe, u * cfg.s_thres, cfg.s_thres + u * (1.0 - cfg.s_thres))


def kind_cdf(cfg: FaultCfg, device) -> torch.Tensor:
    """The cumulative weights of ``cfg.kinds`` over :data:`SAMPLED_KINDS` (a host-to-device copy: made outside the
    captured step, :class:`MotorFaults` keeps it)."""
    weights = torch.tensor([cfg.kinds.get(k, 0.0) for k in SAMPLED_KINDS], device=device)
    return torch.cumsum(weights / weights.sum(), 0)


def sample_episode_faults(n: int, cfg: FaultCfg, generator: torch.Generator | None, device, dt: float,
                          max_episode_length: int, cdf: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
    """The faults of ``n`` new episodes, as :class:`FaultState`'s per-joint tensors (n, 12): ``healthy``,
    ``fault_alpha``, ``fault_onset``, ``kind``, ``period``, ``enc_kind``, ``enc_value``, ``enc_onset``; all on the
    device, without host synchronisation.

    Every episode's fault starts at t = 0 (``share_at_start``), never (``share_no_fault``) or at a step
    U{0 .. episode length - 1}. Its kind is Eq. 8 on one joint (the paper) or, with ``cfg.kinds``, drawn from that
    mixture: "lock" and "intermittent" take Eq. 8's joint (strength 0 while locked or cut out), "leg" and
    "two_legs" Eq. 8's alpha on every joint of one leg, or of one front and one rear leg, the encoder kinds Eq. 8's
    joint with its motor healthy. ``cdf``: :func:`kind_cdf` of ``cfg``, made here if not given."""
    kw = dict(device=device, generator=generator)
    strength, joint = sample_faults(n, cfg, generator, device)
    ids = torch.arange(go1.NUM_JOINTS, device=device)
    onehot = joint.unsqueeze(1) == ids  # (one_hot would check its range on the host)
    lo, hi = cfg.strength_range
    healthy = torch.where(onehot, lo + (hi - lo) * torch.rand(n, go1.NUM_JOINTS, **kw), strength)
    u = torch.rand(n, **kw)
    t = torch.randint(0, max_episode_length, (n,), **kw)
    onset = torch.where(u < cfg.share_at_start, 0, torch.where(u < cfg.share_at_start + cfg.share_no_fault, NEVER, t))
    onset = onset.unsqueeze(1)
    never = torch.full((n, go1.NUM_JOINTS), NEVER, dtype=torch.long, device=device)
    out = {"healthy": healthy, "kind": torch.zeros_like(never), "period": torch.ones_like(healthy),
           "enc_kind": torch.zeros_like(never), "enc_value": torch.zeros_like(healthy), "enc_onset": never}
    if cfg.paper_only:  # Eq. 8 alone: no more random numbers drawn than the paper's model needs
        return {**out, "fault_alpha": strength, "fault_onset": torch.where(onehot, onset, never)}
    cdf = kind_cdf(cfg, device) if cdf is None else cdf
    which = (torch.rand(n, 1, **kw) > cdf[:-1]).sum(dim=1)  # index into SAMPLED_KINDS
    is_kind = {k: (which == i).unsqueeze(1) for i, k in enumerate(SAMPLED_KINDS)}
    alpha = strength.gather(1, joint.unsqueeze(1))  # Eq. 8's alpha, (n, 1)
    leg_of = ids // 3
    front = torch.randint(0, 2, (n, 1), **kw)
    rear = torch.randint(2, 4, (n, 1), **kw)
    failed = torch.where(is_kind["leg"], leg_of == joint.unsqueeze(1) // 3,
                         torch.where(is_kind["two_legs"], (leg_of == front) | (leg_of == rear), onehot))
    encoder = is_kind["encoder_stuck"] | is_kind["encoder_bias"] | is_kind["encoder_noise"]
    drive = failed & ~encoder
    intermittent = drive & is_kind["intermittent"]
    plo, phi = cfg.intermittent_period_s
    period_s = plo + (phi - plo) * torch.rand(n, 1, **kw)
    random = torch.rand(n, 1, **kw) < cfg.intermittent_random_share
    blo, bhi = cfg.encoder_bias_range
    bias = torch.where(torch.rand(n, 1, **kw) < 0.5, -1.0, 1.0) * (blo + (bhi - blo) * torch.rand(n, 1, **kw))
    nlo, nhi = cfg.encoder_noise_range
    sigma = nlo + (nhi - nlo) * torch.rand(n, 1, **kw)
    enc = failed & encoder
    out.update(
        fault_alpha=torch.where(drive, torch.where(is_kind["lock"] | is_kind["intermittent"], 0.0, alpha), healthy),
        fault_onset=torch.where(drive, onset, never),
        kind=torch.where(drive & is_kind["lock"], MOTOR_KINDS.index("lock"), torch.where(
            intermittent, torch.where(random, MOTOR_KINDS.index("intermittent_random"),
                                      MOTOR_KINDS.index("intermittent")), 0)),
        period=torch.where(intermittent, period_s / dt, 1.0),
        enc_kind=torch.where(enc, 1 + torch.where(is_kind["encoder_stuck"], 0, torch.where(
            is_kind["encoder_bias"], 1, 2)), 0),
        enc_value=torch.where(enc, torch.where(is_kind["encoder_bias"], bias, sigma), 0.0),
        enc_onset=torch.where(enc, onset, never),
    )
    return out


# ---------------------------------------------------------------------------------------------------------------
# ---------------------------------------------------------------------------------------------------------------
class FaultState:
    """Each world's faults, per joint (num_envs, 12), and what they do at a policy step.

    Drive: ``healthy`` strengths (before any fault), ``fault_alpha``, ``fault_onset`` (policy step, NEVER: none),
    ``kind`` (index into :data:`MOTOR_KINDS`), ``period`` (intermittent, policy steps). Encoder: ``enc_kind`` (0
    none, else 1 + index into :data:`ENCODER_KINDS`), ``enc_value``, ``enc_onset``. After :meth:`update`:
    ``strength`` in force (part of mu), ``locked`` and ``lock_q`` (the angle a locked joint is held at),
    ``fault_active`` (num_envs,): some fault of the world has started.
    """

    def __init__(self, num_envs: int, device: torch.device | str, dt: float) -> None:
        n, self.num_envs, self.device, self.dt = num_envs, num_envs, torch.device(device), dt
        f32 = dict(device=self.device, dtype=torch.float32)
        never = dict(size=(n, go1.NUM_JOINTS), fill_value=NEVER, dtype=torch.long, device=self.device)
        self.healthy = torch.ones(n, go1.NUM_JOINTS, **f32)
        self.fault_alpha = torch.ones(n, go1.NUM_JOINTS, **f32)
        self.fault_onset = torch.full(**never)
        self.kind = torch.zeros(n, go1.NUM_JOINTS, dtype=torch.long, device=self.device)
        self.period = torch.ones(n, go1.NUM_JOINTS, **f32)
        self.enc_kind = torch.zeros(n, go1.NUM_JOINTS, dtype=torch.long, device=self.device)
        self.enc_value = torch.zeros(n, go1.NUM_JOINTS, **f32)
        self.enc_onset = torch.full(**never)
        self.strength = self.healthy.clone()
        self.locked = torch.zeros(n, go1.NUM_JOINTS, dtype=torch.bool, device=self.device)
        self.lock_q = torch.zeros(n, go1.NUM_JOINTS, **f32)
        self.stuck_q = torch.zeros(n, go1.NUM_JOINTS, **f32)
        self._latched = torch.zeros_like(self.locked)  # the drive fault has started (lock_q captured)
        self._enc_latched = torch.zeros_like(self.locked)  # the encoder fault has started (stuck_q captured)
        self._cut = torch.zeros_like(self.locked)  # intermittent_random: cut out now
        self.fault_active = torch.zeros(n, dtype=torch.bool, device=self.device)
        self.scripted = False
        self.random_draws = False
        """Whether :meth:`update` / :meth:`corrupt` draw random numbers (random intermittent motors, encoder noise)."""
        self.encoder_faults = False
        """Whether some world may have an encoder fault (else :meth:`corrupt` need not run). Both flags are Python
        choices that a recorded step bakes in (:meth:`MotorFaults.python_choices`)."""

    def set_scripted(self, specs: list[FaultSpec]) -> None:
        """Every world: healthy strengths 1 and the given faults (play and evaluation), kept over resets."""
        self.set_scripted_worlds([specs] * self.num_envs)

    def set_scripted_worlds(self, specs_per_world: list[list[FaultSpec]]) -> None:
        """World w gets the faults ``specs_per_world[w]`` (a joint named twice keeps its later drive or encoder
        fault), healthy strengths 1, kept over resets."""
        if len(specs_per_world) != self.num_envs:
            raise ValueError(f"{len(specs_per_world)} fault lists for {self.num_envs} worlds")
        n, j = self.num_envs, go1.NUM_JOINTS
        alpha, onset = torch.ones(n, j), torch.full((n, j), NEVER, dtype=torch.long)
        kind, period = torch.zeros(n, j, dtype=torch.long), torch.ones(n, j)
        enc_kind, enc_value = torch.zeros(n, j, dtype=torch.long), torch.zeros(n, j)
        enc_onset = torch.full((n, j), NEVER, dtype=torch.long)
        for w, specs in enumerate(specs_per_world):
            for s in specs:
                step = int(round(s.onset_s / self.dt))
                if s.kind in ENCODER_KINDS:
                    enc_kind[w, s.joint] = 1 + ENCODER_KINDS.index(s.kind)
                    enc_value[w, s.joint], enc_onset[w, s.joint] = s.value, step
                else:
                    kind[w, s.joint] = MOTOR_KINDS.index(s.kind)
                    alpha[w, s.joint] = 0.0 if s.kind == "lock" else s.alpha
                    onset[w, s.joint] = step
                    period[w, s.joint] = s.value / self.dt if s.kind.startswith("intermittent") else 1.0
        dev = self.device
        self.set_scripted_per_world(alpha.to(dev), onset.to(dev), kind=kind.to(dev), period=period.to(dev),
                                    enc_kind=enc_kind.to(dev), enc_value=enc_value.to(dev), enc_onset=enc_onset.to(dev))

    def set_scripted_per_world(self, alpha: torch.Tensor, onset_steps: torch.Tensor, *, kind=None, period=None,
                               enc_kind=None, enc_value=None, enc_onset=None) -> None:
        """Per-world scripted faults (evaluation): strengths ``alpha`` (N, 12) from policy step ``onset_steps``
        (N, 12) on (NEVER: healthy), weak motors unless ``kind`` says otherwise, no encoder fault unless given;
        healthy strengths 1, kept over resets."""
        kind = kind if kind is not None else torch.zeros_like(self.kind)
        enc_kind = enc_kind if enc_kind is not None else torch.zeros_like(self.enc_kind)
        enc_onset = enc_onset if enc_onset is not None else torch.full_like(self.enc_onset, NEVER)
        # a fault scripted again as it was keeps what it captured (a lock's angle, a stuck reading), as a live
        # viewer needs when it adds a fault to others; a new or changed one starts afresh at its onset
        self._latched = self._latched & (self.fault_onset == onset_steps) & (self.kind == kind)
        self._enc_latched = self._enc_latched & (self.enc_onset == enc_onset) & (self.enc_kind == enc_kind)
        self.scripted = True
        self.healthy.fill_(1.0)
        self.fault_alpha.copy_(alpha)
        self.fault_onset.copy_(onset_steps)
        self.kind.copy_(kind)
        self.period.copy_(period if period is not None else torch.ones_like(self.period))
        self.enc_kind.copy_(enc_kind)
        self.enc_value.copy_(enc_value if enc_value is not None else torch.zeros_like(self.enc_value))
        self.enc_onset.copy_(enc_onset)
        # host reads, once per script (not in a step): what the steps must compute
        flags = torch.stack([(self.kind == MOTOR_KINDS.index("intermittent_random")).any(),
                             (self.enc_kind == 1 + ENCODER_KINDS.index("enc_noise")).any(),
                             (self.enc_kind > 0).any()]).tolist()
        self.random_draws, self.encoder_faults = flags[0] or flags[1], flags[2]

    def restart(self, mask: torch.Tensor) -> None:
        """A new episode in the worlds of ``mask``: their faults start again from their onsets."""
        m1 = mask.unsqueeze(1)
        self._latched = self._latched & ~m1
        self._enc_latched = self._enc_latched & ~m1

    def update(self, step: torch.Tensor, dof_pos: torch.Tensor, generator: torch.Generator | None = None) -> None:
        """The drive faults in force at policy step ``step`` (N,) of each world's episode, whose joint angles are
        ``dof_pos`` (N, 12): ``strength``, ``locked``, ``lock_q`` and ``fault_active``."""
        s1 = step.unsqueeze(1)
        active = s1 >= self.fault_onset
        fresh = active & ~self._latched
        self.lock_q = torch.where(fresh, dof_pos, self.lock_q)
        self._latched = self._latched | active
        since = (s1 - self.fault_onset).clamp(min=0).float()
        periodic_cut = torch.remainder(torch.floor(since / self.period), 2.0) == 0.0
        if self.random_draws:
            toggle = torch.rand(self.kind.shape, device=self.device, generator=generator) < 1.0 / self.period
            self._cut = torch.where(fresh, True, self._cut ^ toggle)
        k = self.kind
        on = torch.where(k == 2, periodic_cut, torch.where(k == 3, self._cut, True))  # alpha in force, not healthy
        self.strength = torch.where(active & on, self.fault_alpha, self.healthy)
        self.locked = active & (k == 1)
        enc_active = s1 >= self.enc_onset
        self.fault_active = ((active & (self.fault_onset < NEVER)) | (enc_active & (self.enc_kind > 0))).any(dim=1)

    def corrupt(self, o_t: torch.Tensor, step: torch.Tensor, dof_pos: torch.Tensor, default_dof_pos: torch.Tensor,
                pos_scale: float, generator: torch.Generator | None = None) -> torch.Tensor:
        """o_t (N, 49) with the encoder faults in force at ``step`` (N,): the joint-position slice read from the
        faulty encoders (scaled by ``pos_scale`` about ``default_dof_pos``), stuck velocities 0; ``dof_pos`` (N, 12)
        the true angles."""

        active = (step.unsqueeze(1) >= self.enc_onset) & (self.enc_kind > 0)
        self.stuck_q = torch.where(active & ~self._enc_latched, dof_pos, self.stuck_q)
        self._enc_latched = self._enc_latched | active
        k = torch.where(active, self.enc_kind, 0)
        stuck = k == 1
        offset = torch.where(k == 2, self.enc_value, 0.0)
        if self.random_draws:
            noise = torch.randn(dof_pos.shape, device=self.device, generator=generator)
            offset = offset + torch.where(k == 3, self.enc_value * noise, 0.0)
        jp, jv = POLICY_SLICES["joint_pos"], POLICY_SLICES["joint_vel"]
        pos = torch.where(stuck, (self.stuck_q - default_dof_pos) * pos_scale, o_t[:, jp]) + offset * pos_scale
        vel = torch.where(stuck, 0.0, o_t[:, jv])
        return torch.cat([o_t[:, : jp.start], pos, vel, o_t[:, jv.stop:]], dim=1)


# ---------------------------------------------------------------------------------------------------------------
class MotorFaults(FaultState):
    """The faults of every world, sampled for training (Eq. 8, or ``FaultCfg.kinds``) or scripted, written into
    the simulator's per-world actuator gains, effort limits and joint limits at every policy step."""

    BATCHED_FIELDS = ("actuator_gainprm", "actuator_biasprm", "actuator_forcerange", "jnt_range", "jnt_solref",
                      "jnt_solimp")
    """Model fields that must be per world (``put_model(batch_sizes=...)``)."""

    def __init__(self, cfg: FaultCfg, sim, max_episode_length: int, dt: float, generator: torch.Generator) -> None:
        super().__init__(sim.num_envs, sim.device, dt)
        self.cfg = cfg
        self.max_episode_length = max_episode_length
        self.generator = generator
        m = sim.m
        import warp as wp  # only the env's writer needs warp: the fault model and grammar above need torch alone

        self._gain = wp.to_torch(m.actuator_gainprm)  # (N, nu, 10)
        self._bias = wp.to_torch(m.actuator_biasprm)
        self._forcerange = wp.to_torch(m.actuator_forcerange)  # (N, nu, 2)
        self._jnt_range = wp.to_torch(m.jnt_range)  # (N, njnt, 2)
        self._solref = wp.to_torch(m.jnt_solref)  # (N, njnt, 2)
        self._solimp = wp.to_torch(m.jnt_solimp)  # (N, njnt, 5)
        tensors = (self._gain, self._bias, self._forcerange, self._jnt_range, self._solref, self._solimp)
        for name, t in zip(self.BATCHED_FIELDS, tensors):
            if t.shape[0] != self.num_envs:
                raise ValueError(f"{name} must be batched per world (put_model batch_sizes) for motor faults")
        self._kp = self._gain[0, :, 0].clone()
        self._kd = -self._bias[0, :, 2].clone()
        self._limit = self._forcerange[0, :, 1].clone()
        mjm = sim.mjm
        self._jnt = torch.tensor([mjm.joint(f"{name}_joint").id for name in go1.JOINT_NAMES], device=self.device)
        self._range0 = self._jnt_range[0, self._jnt].clone()  # (12, 2)
        self._solref0 = self._solref[0, self._jnt].clone()
        self._solimp0 = self._solimp[0, self._jnt].clone()
        self._lock_solref = torch.tensor(cfg.lock_solref, device=self.device)
        self._lock_solimp = torch.tensor(cfg.lock_solimp, device=self.device)
        self._is_calf = torch.zeros(go1.NUM_JOINTS, dtype=torch.bool, device=self.device)
        self._is_calf[list(go1.CALF_JOINTS)] = True
        self._sampled_flags()

    def _sampled_flags(self) -> None:
        """``random_draws``, ``encoder_faults`` and the kinds' cumulative weights of the sampled distribution ``cfg``
        (the weights made only when ``cfg`` changed, so never inside a captured step)."""
        if getattr(self, "_cdf_cfg", None) is not self.cfg:
            self._cdf, self._cdf_cfg = kind_cdf(self.cfg, self.device), self.cfg
        k = self.cfg.kinds
        self.random_draws = (k.get("intermittent", 0.0) > 0.0 and self.cfg.intermittent_random_share > 0.0
                             or k.get("encoder_noise", 0.0) > 0.0)
        self.encoder_faults = any(k.get(e, 0.0) > 0.0 for e in ("encoder_stuck", "encoder_bias", "encoder_noise"))

    def python_choices(self) -> tuple:
        """What a recorded step bakes in (``Go1Env._python_choices``)."""
        return (self.scripted, id(self.cfg), self.random_draws, self.encoder_faults)

    def resample(self, mask: torch.Tensor) -> None:
        """New fault and onset for the worlds in ``mask`` (:func:`sample_episode_faults`; scripted faults are kept,
        and start again from their onsets)."""
        self.restart(mask)
        if self.scripted:
            return
        self._sampled_flags()  # the adaptor phase may have swapped its cfg in
        new = sample_episode_faults(self.num_envs, self.cfg, self.generator, self.device, self.dt,
                                    self.max_episode_length, self._cdf)
        m1 = mask.unsqueeze(1)
        for name in ("healthy", "fault_alpha", "fault_onset", "kind", "period", "enc_kind", "enc_value", "enc_onset"):
            setattr(self, name, torch.where(m1, new[name], getattr(self, name)))

    def apply(self, episode_length_buf: torch.Tensor, dof_pos: torch.Tensor) -> None:
        """Strengths in force at this policy step, written into the per-world gains and joint limits (Eqs. 7, 9;
        locked joints)."""
        self.update(episode_length_buf, dof_pos, self.generator)
        s = self.strength
        self._gain[:, :, 0] = s * self._kp
        self._bias[:, :, 1] = -s * self._kp
        self._bias[:, :, 2] = -s * self._kd
        self._forcerange[:, :, 0] = -s * self._limit
        self._forcerange[:, :, 1] = s * self._limit
        rng, solref, solimp = joint_limits(self, self._range0, self._is_calf, self.cfg, self._solref0, self._solimp0,
                                           self._lock_solref, self._lock_solimp)
        self._jnt_range[:, self._jnt] = rng
        self._solref[:, self._jnt] = solref
        self._solimp[:, self._jnt] = solimp


def joint_limits(state: FaultState, range0: torch.Tensor, is_calf: torch.Tensor, cfg: FaultCfg, solref0, solimp0,
                 lock_solref, lock_solimp) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Each world's joint ranges (N, 12, 2), limit solref (N, 12, 2) and solimp (N, 12, 5) under ``state``'s
    faults: constraint C (Eq. 9) on calves weaker than s_thres, lock_q +- lock_tolerance with the stiff limit on
    locked joints, the model's (``range0`` (12, 2), ``solref0``, ``solimp0``) elsewhere."""
    weak_calf = is_calf & (state.strength < cfg.s_thres)
    lower = torch.where(weak_calf, -cfg.calf_limit, range0[:, 0])
    upper = range0[:, 1].expand_as(lower)
    locked = state.locked
    tol = cfg.lock_tolerance
    rng = torch.stack([torch.where(locked, state.lock_q - tol, lower), torch.where(locked, state.lock_q + tol, upper)],
                      dim=-1)
    l3 = locked.unsqueeze(-1)
    return rng, torch.where(l3, lock_solref, solref0), torch.where(l3, lock_solimp, solimp0)


class MjJointLimits:
    """Constraint C (Eq. 9) and the locks of a :class:`FaultState` written into a MuJoCo C model's joint ranges and
    limit parameters, as :class:`MotorFaults` writes them into mujoco_warp's (sim-to-sim, the simulated robot of
    ``ftnet.deploy``). Works on the model's arrays: no MuJoCo import here."""

    def __init__(self, model) -> None:
        self.model = model
        self.joints = [model.joint(f"{name}_joint").id for name in go1.JOINT_NAMES]
        # the C model is in double precision
        self.limits0 = [torch.as_tensor(x[self.joints], dtype=torch.float64)
                        for x in (model.jnt_range, model.jnt_solref, model.jnt_solimp)]
        self.is_calf = torch.zeros(go1.NUM_JOINTS, dtype=torch.bool)
        self.is_calf[list(go1.CALF_JOINTS)] = True

    def write(self, state: FaultState, cfg: FaultCfg) -> None:
        lock = (torch.tensor(cfg.lock_solref, dtype=torch.float64), torch.tensor(cfg.lock_solimp, dtype=torch.float64))
        rng, solref, solimp = joint_limits(state, self.limits0[0], self.is_calf, cfg, self.limits0[1], self.limits0[2],
                                           *lock)
        m = self.model
        m.jnt_range[self.joints] = rng[0].double().numpy()
        m.jnt_solref[self.joints] = solref[0].double().numpy()
        m.jnt_solimp[self.joints] = solimp[0].double().numpy()
