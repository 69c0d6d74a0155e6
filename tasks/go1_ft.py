"""go1_ft: FT-Net training (paper Sec. III-IV): motor faults at any moment (Eq. 7-9), undulating terrain in
[-5, 5] cm, rigid-body randomisation, all of Table I (heuristic terms included), and the privileged parameters
mu for E_theta and the critic, the 30-step history for E_phi."""

import dataclasses

from ftnet.config import (
    AdaptorCfg, DomainRandCfg, EnvCfg, FaultCfg, ObservationsCfg, RewardsCfg, SimCfg, TaskCfg, TerminationCfg,
    TerrainCfg, TrainCfg,
)

TASK = TaskCfg(
    name="go1_ft",
    description="Go1 with motor failures on undulating terrain (FT-Net environment)",
    env=EnvCfg(
        terrain=TerrainCfg(kind="undulating", undulation=0.05),
        faults=FaultCfg(enabled=True),
        domain_rand=DomainRandCfg(enabled=True),
        observations=ObservationsCfg(privileged=True, history_length=30),
        rewards=RewardsCfg(heuristics="ftnet"),  # Table I with the VHIP and support-polygon terms
        # a complete failure makes the robot collapse; it must learn to get up, so touching the ground with the
        # trunk or a thigh does not end the episode, only tipping over does
        termination=TerminationCfg(body_contact=False, max_tilt=1.2),
        # the heightfield makes more contacts than a plane (measured: at most 11 contacts and 44 constraint rows
        # per world, docs/results/scene_sizes.json); overflow is logged as Sim/overflow_worlds
        sim=SimCfg(nconmax=32, njmax=128),
    ),
    # FT-Net: pi and E_theta by PPO, E_phi regressed concurrently (Fig. 2); the critic also sees mu. PPO ends
    # with 150 iterations of E_phi on its own rollouts (policy frozen): without them E_phi, regressed only on
    # E_theta-driven states, lets the deployed policy drift (ftnet.learning.runner's docstring has the measurement)
    train=TrainCfg(
        experiment_name="go1_ft",
        max_iterations=2000,
        adaptor=AdaptorCfg(after_iterations=150),
        critic_obs_groups=("critic", "privileged"),
    ),
)


def with_heuristics(name: str, heuristics: str, description: str) -> TaskCfg:
    """go1_ft with another set of heuristic terms (``RewardsCfg.heuristics``: a variant of
    ``ftnet.envs.rewards.HEURISTIC_WEIGHTS``), under its own task and experiment name."""
    return dataclasses.replace(
        TASK, name=name, description=description,
        env=dataclasses.replace(TASK.env, rewards=dataclasses.replace(TASK.env.rewards, heuristics=heuristics)),
        train=dataclasses.replace(TASK.train, experiment_name=name),
    )
