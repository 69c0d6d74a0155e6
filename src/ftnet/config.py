"""Typed, frozen configuration dataclasses for ftnet environments and training.

Every field is keyword-only and documented where it is declared. Configs are never mutated after construction:
derive a variant with :func:`dataclasses.replace` (tasks in ``tasks/`` do exactly that).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal, Mapping

from ftnet import go1


def _frozen_map(d: Mapping[str, float]) -> Mapping[str, float]:
    return MappingProxyType(dict(d))


# --- what the env is made of: terrain (ftnet.envs.terrain), motor faults (ftnet.envs.faults), rigid-body
# randomisation (ftnet.envs.randomization) ---------------------------------------------------------------
TerrainKind = Literal["flat", "undulating", "slope", "cobble", "steps"]


@dataclass(frozen=True, kw_only=True)
class TerrainCfg:
    """Which ground the worlds stand on."""

    kind: TerrainKind = "flat"
    """flat (an infinite plane), undulating (training), slope, cobble or steps (evaluation)."""
    size: tuple[float, float] = (24.0, 24.0)
    """Extent in x and y (m); robots are spread over it and an episode ends at its border."""
    resolution: float = 0.1
    """Grid spacing of the heightfield (m)."""
    undulation: float = 0.05
    """undulating: heights are U(-undulation, undulation) (m) on a coarse grid..."""
    undulation_cell: float = 0.2
    """...of this spacing (m), linearly interpolated onto the heightfield grid."""
    slope: float = 0.15
    """slope: rise over run of the incline (0.15 = 8.5 deg); the ground rises along +x and -x from the centre."""
    cobble_size: float = 0.2
    """cobble: side of the square stones (m)..."""
    cobble_height: float = 0.05
    """...each U(0, cobble_height) high (m)."""
    step_height: float = 0.05
    """steps: rise of each step (m)..."""
    step_width: float = 0.4
    """...and its run (m); concentric square steps rising from the centre."""
    border: float = 1.0
    """Width (m) of the band along the edge that ends an episode (out of terrain) and where no robot spawns."""
    seed: int = 0
    """Seed of the random terrains."""


SAMPLED_KINDS = ("weak", "lock", "leg", "two_legs", "intermittent", "encoder_stuck", "encoder_bias", "encoder_noise")
"""What ``FaultCfg.kinds`` may weight: an episode's fault is one of these."""


@dataclass(frozen=True, kw_only=True)
class FaultCfg:
    """Motor-failure model of Sec. III-B, and the other fault kinds that training may sample."""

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
    kinds: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({"weak": 1.0}))
    """Not in the paper: which fault an episode's failure is, kind -> weight (normalised). "weak": Eq. 8 on one
    joint (the paper, the default); "lock": one joint locked; "leg": Eq. 8's alpha on the hip, thigh and calf of
    one leg; "two_legs": the same on a front and a rear leg (same or opposite sides); "intermittent": one motor cut
    out and back in (period U(``intermittent_period_s``), at random in ``intermittent_random_share`` of them);
    "encoder_stuck" / "encoder_bias" / "encoder_noise": one joint's encoder (``encoder_bias_range``,
    ``encoder_noise_range``)."""
    lock_tolerance: float = 0.001
    """A locked joint's range is its angle at the onset +- this (rad)."""
    lock_solref: tuple[float, float] = (0.01, 1.0)
    """MuJoCo solref (time constant, damping ratio) of a locked joint's limit: 2 physics steps, the stiffest MuJoCo
    advises (the model's own limits: 0.02)."""
    lock_solimp: tuple[float, float, float, float, float] = (0.99, 0.99, 0.001, 0.5, 2.0)
    """MuJoCo solimp of a locked joint's limit (the model's own: 0.9, 0.95, 0.001, 0.5, 2)."""
    intermittent_period_s: tuple[float, float] = (0.2, 1.0)
    """Sampled intermittent motors: the period (or mean dwell) ~ U(this), s."""
    intermittent_random_share: float = 0.5
    """Sampled intermittent motors: the share that switch at random rather than periodically."""
    encoder_bias_range: tuple[float, float] = (0.05, 0.3)
    """Sampled encoder biases: |bias| ~ U(this), rad, either sign."""
    encoder_noise_range: tuple[float, float] = (0.01, 0.1)
    """Sampled encoder noise: standard deviation ~ U(this), rad."""

    def __post_init__(self) -> None:
        kinds = dict(self.kinds)
        unknown = sorted(set(kinds) - set(SAMPLED_KINDS))
        if unknown or not kinds or min(kinds.values()) < 0.0 or sum(kinds.values()) <= 0.0:
            raise ValueError(f"FaultCfg.kinds must weight some of {', '.join(SAMPLED_KINDS)} (weights >= 0, not all "
                             f"0), got {kinds}")
        object.__setattr__(self, "kinds", MappingProxyType(kinds))

    @property
    def paper_only(self) -> bool:
        """Whether every sampled fault is the paper's (Eq. 8 on one joint)."""
        return all(w == 0.0 for k, w in self.kinds.items() if k != "weak")


@dataclass(frozen=True, kw_only=True)
class DomainRandCfg:
    """Ranges of the rigid-body randomisation (mu[12:24])."""

    enabled: bool = False
    added_base_mass: tuple[float, float] = (-1.0, 2.0)
    """Added trunk mass (kg)."""
    base_com_offset: float = 0.03
    """Trunk COM offset, each axis U(-v, v) (m)."""
    leg_mass_scale: tuple[float, float] = (0.9, 1.1)
    """Scale of each leg's link masses and inertias."""
    foot_friction: tuple[float, float] = (0.5, 1.25)
    """Sliding friction of each foot (feet have contact priority, so theirs is the friction used)."""


@dataclass(frozen=True, kw_only=True)
class SimCfg:
    """Physics (mujoco_warp) settings."""

    dt: float = 0.005
    """Physics time step (s)."""
    decimation: int = 4
    """Physics steps per policy step: policy at 1 / (dt * decimation) = 50 Hz."""
    nconmax: int = 16
    """Contacts allocated per world (mujoco_warp pools them over all worlds)."""
    njmax: int = 80
    """Constraint rows allocated per world (4 per pyramidal contact, plus joint limits)."""
    max_qvel: float = 1000.0
    """A world whose state is not finite or whose |qvel| exceeds this (rad/s, m/s) is reset and counted
    (``Sim/nonfinite_resets``): a physics blow-up does not end the run."""
    use_graph: bool = True
    """Run the decimated physics step as one captured graph (CUDA graph on GPU, warp's CPU capture on CPU)."""
    capture_env_step: bool = False
    """Record the torch part of ``Go1Env.step`` (everything after the physics) once and replay it
    (:mod:`ftnet.capture`: a CUDA graph on GPU, recorded aten ops on the CPU). Off: eager, as in the paper's
    tasks; ``train.py --capture_env_step`` turns it on."""


@dataclass(frozen=True, kw_only=True)
class CommandsCfg:
    """Velocity commands (v_x, v_y, omega_z) in the base yaw frame."""

    lin_vel_x: tuple[float, float] = (-1.0, 1.0)
    """Range of the forward velocity command (m/s); contains the paper's 0.35 m/s walk."""
    lin_vel_y: tuple[float, float] = (-0.5, 0.5)
    """Range of the lateral velocity command (m/s)."""
    ang_vel_yaw: tuple[float, float] = (-1.0, 1.0)
    """Range of the yaw rate command (rad/s)."""
    resampling_time_s: float = 10.0
    """Commands are redrawn every this many seconds (and at every reset)."""
    standing_threshold: float = 0.2
    """A drawn planar command with |v_xy| below this is set to zero, so standing still is trained too."""
    heading_command: bool = False
    """legged_gym's heading mode: instead of a drawn yaw rate, each world draws a target heading from ``heading``
    and its yaw-rate command is recomputed every step, clip(heading_gain * wrap(target - yaw), ang_vel_yaw)
    (:func:`ftnet.envs.math.heading_command`): the policy trains inside the loop that holds a line, the loop an
    operator (or Table II's FD protocol with ``--heading_gain``) closes. Not in the paper (issue 54: FD)."""
    heading: tuple[float, float] = (-math.pi, math.pi)
    """Range of the drawn target heading (rad, world frame), with ``heading_command``."""
    heading_gain: float = 0.5
    """Yaw-rate command per radian of heading error (1/s), with ``heading_command``; legged_gym's 0.5."""


@dataclass(frozen=True, kw_only=True)
class InitCfg:
    """Randomised initial state at every reset."""

    base_height: float = go1.INIT_BASE_HEIGHT
    """Trunk height above the ground at spawn (m)."""
    joint_pos_noise: float = 0.1
    """Joint positions are the default pose plus U(-noise, noise) (rad), clipped to the joint range."""
    base_lin_vel: float = 0.5
    """Initial base linear velocity, each axis U(-v, v) (m/s)."""
    base_ang_vel: float = 0.5
    """Initial base angular velocity, each axis U(-w, w) (rad/s)."""
    yaw_range: float = math.pi
    """Initial heading U(-yaw_range, yaw_range) (rad)."""


@dataclass(frozen=True, kw_only=True)
class ObservationsCfg:
    """Scales and noise of the observation o_t (paper Sec. III-A, 49 values).

    o_t = [omega * ang_vel, g, cmd * (lin_vel, lin_vel, ang_vel), (q - q_default) * dof_pos, qdot * dof_vel,
    a_{t-1}, c_t]. Noise is uniform, U(-1, 1) * noise * scale * noise_level, on the policy group only.
    """

    lin_vel_scale: float = 2.0
    ang_vel_scale: float = 0.25
    dof_pos_scale: float = 1.0
    dof_vel_scale: float = 0.05
    contact_force_scale: float = 0.01
    """Scale of the privileged foot contact forces in the critic group (1/N)."""
    contact_threshold: float = 1.0
    """A foot is in contact when its normal force exceeds this (N): the booleans c_t."""
    add_noise: bool = True
    noise_level: float = 1.0
    ang_vel_noise: float = 0.2
    gravity_noise: float = 0.05
    dof_pos_noise: float = 0.01
    dof_vel_noise: float = 1.5
    clip: float = 100.0
    """Observations are clipped to [-clip, clip]."""
    history_length: int = 0
    """Keep the ``"history"`` group (num_envs, N, 49): o_{t-1} ... o_{t-N}, row 0 the most recent, as the policy
    saw them (with noise); a reset world's history is filled with its first observation. 0: no history (N = 30
    for the adaptor E_phi, Eq. 10)."""
    privileged: bool = False
    """Add the ``"privileged"`` group mu (211 values: motor strengths 12, rigid-body properties 12, height map
    187; Sec. III-A) and append it to the critic group."""


TABLE_I_WEIGHTS = _frozen_map(
    {
        "tracking_lin_vel": 1.0,
        "tracking_ang_vel": 0.5,
        "lin_vel_z": -2.0,
        "ang_vel_xy": -0.01,
        "action_rate": -0.02,
        "joint_acc": -2.5e-7,
        "feet_air_time": 0.6,
        "joint_motion_cosmetic_front": -0.05,
        "joint_motion_cosmetic_rear": -0.2,
    }
)
"""The non-heuristic reward terms of the paper's Table I with their weights w_i."""

HEURISTIC_WEIGHTS = MappingProxyType(
    {
        # Table I, red rows (Sec. III-A.2)
        "ftnet": _frozen_map({"vhip_angle": -0.015, "vhip_acceleration": -0.01, "support_polygon_distance": -0.01}),
        # Table I exactly as printed, whatever "ftnet" becomes (go1_ft_paper)
        "ftnet_paper": _frozen_map({"vhip_angle": -0.015, "vhip_acceleration": -0.01,
                                    "support_polygon_distance": -0.01}),
        # the baseline [29]: Table I without the heuristic terms
        "none": _frozen_map({}),
        # GCPO [25]: recovery encouraged with a ||ZMP - COM|| penalty (weight ours: the scale of the ftnet terms)
        "gcpo": _frozen_map({"zmp_com_distance": -0.02}),
        # ACDR [8]: a constant penalty while a fault is active (weight ours)
        "acdr": _frozen_map({"fault_active": -0.1}),
    }
)
"""Reward terms (and weights) added by each heuristic variant of Sec. IV-E."""


RAMPED_TERMS = frozenset({n for w in HEURISTIC_WEIGHTS.values() for n in w} | {
    "vhip_angle_deadzone", "vhip_acceleration_abs", "support_polygon_distance_fault", "support_polygon_margin",
    "support_polygon_shortfall", "feet_air_time_variance", "failed_foot_contact"})
"""The terms ``RewardsCfg.heuristic_ramp`` scales: every heuristic variant's, the other forms of Eqs. 3-6 and the
failed foot's contact penalty."""


@dataclass(frozen=True, kw_only=True)
class RewardsCfg:
    """Reward R_t = sum_i w_i r_i (paper Table I); each r_i is a function of that name in :mod:`ftnet.envs.rewards`."""

    weights: Mapping[str, float] = field(default_factory=lambda: TABLE_I_WEIGHTS)
    """Term name -> weight w_i. Terms with weight 0 are not computed. Weights are multiplied by the policy dt
    (legged_gym's convention, which Table I's weights follow)."""
    tracking_sigma: float = 0.25
    """Tracking terms are exp(-err^2 / sigma); sigma = 0.25 gives Table I's exp(-4 err^2)."""
    feet_air_time_target: float = 0.5
    """Table I's 0.5 s in sum_f (t_air,f - 0.5)."""
    only_positive_rewards: bool = True
    """Clip the total reward at zero from below (legged_gym default): avoids learning early termination."""
    vhip_angle_deadzone: float = 0.1
    """theta_0 (rad) of ``vhip_angle_deadzone``, max(theta - theta_0, 0)."""
    support_shortfall_tolerance: float = 0.04
    """Distance (m) COM^proj may lie outside its support before ``support_polygon_shortfall`` counts it, and what a
    step on one foot or none costs: about a trot's swing off its diagonal (75th percentile 4.5 cm on
    go1_ft_noheur's trot in go1_ft's training env; docs/reproduction.md, the second screen)."""
    feet_air_time_variance_clip: float = 0.5
    """Air and contact times are clipped at this (s) in ``feet_air_time_variance``."""
    heuristics: str = "none"
    """Heuristic terms added to ``weights``: "ftnet" (go1_ft's: VHIP angle, VHIP acceleration, support polygon, now
    Table I's weights), "ftnet_paper" (Table I exactly as printed, go1_ft_paper), "none" (the baseline), "gcpo"
    (||ZMP - COM||) or "acdr" (constant penalty under a fault); Sec. IV-E."""

    heuristic_ramp: tuple[int, int] | None = None
    """Not in the paper: the heuristic terms (:data:`RAMPED_TERMS`) scaled by a factor that rises linearly from 0
    at PPO iteration ``heuristic_ramp[0]`` to 1 at ``heuristic_ramp[1]``, so that a gait forms before they act
    (a reward curriculum; set per iteration by the runner). None: full weight from the start (the paper)."""
    heuristic_ramp_terms: tuple[str, ...] | None = None
    """The terms ``heuristic_ramp`` scales; None: all of :data:`RAMPED_TERMS`. E.g. ``("failed_foot_contact",)``
    ramps that penalty alone and leaves the variant's own terms at full weight from the start."""
    monitor: tuple[str, ...] = ("vhip_angle", "vhip_acceleration", "support_polygon_distance", "failed_foot_contact")
    """Terms computed and logged unweighted (``Episode_Monitor/<term>``, the per-step mean over each episode)
    whatever their weight, so variants with and without the heuristics can be compared on the same quantities."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "weights", _frozen_map(self.weights))
        if self.heuristics not in HEURISTIC_WEIGHTS:
            raise ValueError(f"heuristics must be one of {sorted(HEURISTIC_WEIGHTS)}, got {self.heuristics!r}")
        if self.heuristic_ramp is not None and not 0 <= self.heuristic_ramp[0] < self.heuristic_ramp[1]:
            raise ValueError(f"heuristic_ramp must be (a, b) with 0 <= a < b, got {self.heuristic_ramp}")
        if self.heuristic_ramp_terms is not None and not set(self.heuristic_ramp_terms) <= RAMPED_TERMS:
            raise ValueError(f"heuristic_ramp_terms {sorted(set(self.heuristic_ramp_terms) - RAMPED_TERMS)} are not "
                             f"heuristic terms; those are {sorted(RAMPED_TERMS)}")

    def all_weights(self) -> dict[str, float]:
        """The terms of the selected heuristic variant and ``weights``; a term in both takes its weight from
        ``weights`` (so ``train.py --reward vhip_acceleration=0`` switches one heuristic term off)."""
        return {**HEURISTIC_WEIGHTS[self.heuristics], **self.weights}


@dataclass(frozen=True, kw_only=True)
class TerminationCfg:
    """When an episode ends."""

    episode_length_s: float = 24.0
    """Episode length (paper Sec. IV: 24 s); reaching it is a time-out (bootstrapped), not a failure."""
    body_contact: bool = True
    """Terminate when the trunk, head or a thigh touches the ground (off where falling and recovering is
    part of the task, as in go1_ft)."""
    body_contact_force: float = 1.0
    """Normal force (N) above which a trunk, head or thigh touch counts as a contact."""
    max_tilt: float = 1.0
    """Terminate when the trunk tilts more than this from upright (rad)."""


@dataclass(frozen=True, kw_only=True)
class EnvCfg:
    """The Go1 environment."""

    num_envs: int = 4096
    """Number of parallel worlds."""
    seed: int = 1
    """Seed of the env's random draws (resets, commands, noise)."""
    action_scale: float = 0.25
    """q_d = q_default + action_scale * a_t."""
    clip_actions: float = 100.0
    """Actions are clipped to [-clip, clip] before scaling."""
    sim: SimCfg = field(default_factory=SimCfg)
    commands: CommandsCfg = field(default_factory=CommandsCfg)
    init: InitCfg = field(default_factory=InitCfg)
    observations: ObservationsCfg = field(default_factory=ObservationsCfg)
    rewards: RewardsCfg = field(default_factory=RewardsCfg)
    termination: TerminationCfg = field(default_factory=TerminationCfg)
    terrain: TerrainCfg = field(default_factory=TerrainCfg)
    faults: FaultCfg = field(default_factory=FaultCfg)
    domain_rand: DomainRandCfg = field(default_factory=DomainRandCfg)

    @property
    def policy_dt(self) -> float:
        return self.sim.dt * self.sim.decimation


@dataclass(frozen=True, kw_only=True)
class PPOCfg:
    """rsl-rl PPO hyperparameters (legged_gym's)."""

    num_learning_epochs: int = 5
    num_mini_batches: int = 4
    clip_param: float = 0.2
    gamma: float = 0.99
    lam: float = 0.95
    value_loss_coef: float = 1.0
    entropy_coef: float = 0.01
    learning_rate: float = 1.0e-3
    max_grad_norm: float = 1.0
    schedule: str = "adaptive"
    desired_kl: float = 0.01
    use_clipped_value_loss: bool = True


@dataclass(frozen=True, kw_only=True)
class AdaptorCfg:
    """FT-Net's encoder E_theta and adaptor E_phi (Sec. III-C, Fig. 2; :mod:`ftnet.learning.models`, :mod:`ftnet.learning.runner`)."""

    latent_dim: int = 8
    """Size of e_theta and e_phi."""
    encoder_hidden_dims: tuple[int, ...] = (256, 128)
    """E_theta: MLP [256, 128, 8] (Sec. IV)."""
    learning_rate: float = 1.0e-3
    """Adam learning rate of E_phi (its own optimiser)."""
    epochs: int = 1
    """Passes of the adaptor regression over each rollout."""
    mini_batches: int = 4
    loss: str = "latent"
    """What E_phi's regression matches: "latent", Eq. 10's ||E_phi(h) - sg(E_theta(mu))||^2; or "action" (not in
    FT-Net), ||pi(o, E_phi(h)) - sg(pi(o, E_theta(mu)))||^2, the policy's mean action with each latent, so that
    E_phi's errors are weighed by what they do to the action (``train.py --adaptor_loss action``)."""
    schedule: str = "concurrent"
    """"concurrent": E_phi regresses e_theta in every PPO iteration (FT-Net); "after": only in the adaptor phase
    after PPO (the two-phase RMA pipeline, EncNetParam)."""
    after_iterations: int = 0
    """Iterations of the adaptor phase that follows PPO, with either schedule: policy and E_theta frozen, rollouts
    driven by E_phi, E_phi regressed on them (:meth:`ftnet.learning.runner.FTNetRunner.learn_adaptor`)."""
    rollout_latent: str = "encoder"
    """Latent driving the rollouts: "encoder" (the paper), "adaptor", or "schedule" (E_phi's share of the
    samples grows linearly from 0 to 1 over ``schedule_iterations``)."""
    schedule_iterations: tuple[int, int] = (0, 1000)
    roa_lambda: float = 0.0
    """Weight of lambda ||E_theta(mu) - sg(E_phi(h))||^2 in PPO's loss (regularized online adaptation, Fu et al.
    2022; not in FT-Net): E_theta pulled towards what E_phi can read from the history. 0: off (the paper). Needs
    GraphPPO's step (``cuda_graph_ppo``)."""
    roa_ramp: tuple[int, int] = (0, 500)
    """lambda rises linearly from 0 to ``roa_lambda`` between these PPO iterations."""
    faults: FaultCfg | None = None
    """The fault distribution of the adaptor phase's rollouts (None: the task's ``EnvCfg.faults``). Not in the
    paper: a phase that over-samples severe faults gives E_phi more of the cases it gets wrong
    (``train.py --adaptor_fault p_s=0.8``; docs/reproduction.md, the adaptor gap)."""


@dataclass(frozen=True, kw_only=True)
class TrainCfg:
    """The rsl-rl runner configuration."""

    experiment_name: str
    """Runs go to <logdir>/<experiment_name>/<timestamp>_<run_name>/."""
    max_iterations: int = 1500
    num_steps_per_env: int = 24
    save_interval: int = 50
    actor_hidden_dims: tuple[int, ...] = (512, 256, 128)
    critic_hidden_dims: tuple[int, ...] = (512, 256, 128)
    activation: str = "elu"
    init_noise_std: float = 1.0
    actor_obs_groups: tuple[str, ...] = ("policy",)
    """Observation groups concatenated into the actor's input (NetParam adds "privileged": raw mu)."""
    adaptor: AdaptorCfg | None = None
    """FT-Net's E_theta and E_phi; None for a plain MLP policy (DRParam, NetParam)."""
    critic_obs_groups: tuple[str, ...] = ("critic",)
    """Observation groups the critic sees (go1_ft adds "privileged", mu)."""
    obs_normalization: bool = False
    """Empirical observation normalisation in rsl-rl (off: o_t is already scaled)."""
    check_for_nan: bool = False
    """rsl-rl's NaN check of every env output, a host synchronisation per observation group and step. Off: the
    env itself resets a world whose state goes non-finite and counts it (``Sim/nonfinite_resets``)."""
    ppo: PPOCfg = field(default_factory=PPOCfg)
    symmetry: bool = False
    """Left-right mirror data augmentation (:mod:`ftnet.envs.symmetry`, rsl-rl's ``Symmetry``): every PPO mini-batch is
    doubled by its mirror image (FR <-> FL, RR <-> RL). Not in the paper; off for its tasks."""
    cuda_graph_ppo: bool = False
    """PPO's mini-batch step recorded once as a CUDA graph and replayed (:class:`ftnet.learning.ppo.GraphPPO`: rsl-rl's
    losses and adaptive learning rate, one launch per mini-batch); off: rsl-rl's own ``PPO.update``."""
    cuda_graph_rollout: bool = False
    """Each PPO iteration's collection (24 x act, env.step, storage writes, and the returns) recorded once and
    replayed as one graph (:mod:`ftnet.learning.rollout`): one launch per iteration; off: rsl-rl's loop. Not a default
    until a card has measured it."""
    matmul_precision: str = "highest"
    """``torch.set_float32_matmul_precision`` for the run: "highest" (float32 matmuls, the runs committed so far)
    or "high" (TF32 tensor cores on CUDA, 10-bit mantissa; no effect on the CPU). GraphPPO's mini-batch step is
    bound by float32 arithmetic, not launches: 76.6 GFLOP per go1_ft mini-batch of 24,576 samples (counted with
    ``torch.utils.flop_counter``; docs/benchmarks.md, where the time goes)."""
    cuda_graph_capture_mode: str = "global"
    """``capture_error_mode`` of GraphPPO's capture (``torch.cuda.graph``): "global" (torch's default: a CUDA call
    that is unsafe during capture invalidates it, from any thread), "thread_local" (only from the capturing thread)
    or "relaxed" (such calls allowed). ``python -m ftnet.perf.bench --cuda_graph_ppo`` checks each against rsl-rl."""

    def to_rsl_rl(self) -> dict[str, Any]:
        """The dict that rsl_rl's OnPolicyRunner takes."""
        actor = {
            "class_name": "MLPModel",
            "hidden_dims": list(self.actor_hidden_dims),
            "activation": self.activation,
            "obs_normalization": self.obs_normalization,
            # rsl-rl's Gaussian, sampled without torch.normal's host read (same actions, bit for bit)
            "distribution_cfg": {"class_name": "ftnet.learning.models:SyncFreeGaussian", "init_std": self.init_noise_std},
        }
        algorithm = {"class_name": "PPO", **dataclasses.asdict(self.ppo)}
        if self.cuda_graph_ppo:
            algorithm.update(class_name="ftnet.learning.ppo:GraphPPO", cuda_graph=True,
                             capture_error_mode=self.cuda_graph_capture_mode)
        if self.symmetry:
            algorithm["symmetry_cfg"] = {"use_data_augmentation": True, "use_mirror_loss": False,
                                         "mirror_loss_coeff": 0.0, "data_augmentation_func": "ftnet.envs.symmetry:augment"}
        if self.adaptor is not None:
            a = self.adaptor
            actor.update(class_name="ftnet.learning.models:FTNetActor", latent_dim=a.latent_dim,
                         encoder_hidden_dims=list(a.encoder_hidden_dims))
            algorithm.update(class_name="ftnet.learning.runner:FTNetPPO", adaptor_lr=a.learning_rate,
                             adaptor_epochs=a.epochs, adaptor_mini_batches=a.mini_batches,
                             adaptor_loss=a.loss, adaptor_schedule=a.schedule, rollout_latent=a.rollout_latent,
                             schedule_iterations=list(a.schedule_iterations))
            if a.roa_lambda > 0:
                algorithm.update(roa_lambda=a.roa_lambda, roa_ramp=list(a.roa_ramp))
        return {
            "num_steps_per_env": self.num_steps_per_env,
            "save_interval": self.save_interval,
            "obs_groups": {"actor": list(self.actor_obs_groups), "critic": list(self.critic_obs_groups)},
            "algorithm": algorithm,
            "actor": actor,
            "critic": {
                "class_name": "MLPModel",
                "hidden_dims": list(self.critic_hidden_dims),
                "activation": self.activation,
                "obs_normalization": self.obs_normalization,
            },
            "logger": "tensorboard",
            "check_for_nan": self.check_for_nan,
        }


@dataclass(frozen=True, kw_only=True)
class TaskCfg:
    """A task: an environment and how to train on it."""

    name: str
    """Task name, as given to ``--task``."""
    description: str
    env: EnvCfg
    train: TrainCfg


def to_dict(cfg: Any) -> Any:
    """A JSON-friendly dict of a config (mappings and tuples included)."""
    if dataclasses.is_dataclass(cfg):
        return {f.name: to_dict(getattr(cfg, f.name)) for f in dataclasses.fields(cfg)}
    if isinstance(cfg, Mapping):
        return {k: to_dict(v) for k, v in cfg.items()}
    if isinstance(cfg, (tuple, list)):
        return [to_dict(v) for v in cfg]
    return cfg
