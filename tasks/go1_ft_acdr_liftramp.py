"""go1_ft_acdr_liftramp: go1_ft_acdr with the failed foot's contact penalty (``failed_foot_contact``, each foot down
on a leg with a motor weaker than s_thres) at -1.0, ramped in from 0 at PPO iteration 200 to full weight at 400
(``RewardsCfg.heuristic_ramp`` on that term alone; ACDR's own term acts from the start). Not in the paper. The
third screen's question (docs/reproduction.md): at -1.0 from the start the penalty trained a walk on three feet on
one seed and kept the other from learning to walk at all; by iteration 200 the other runs had formed a four-foot
gait, so a penalty that starts there meets a gait that already walks."""

import dataclasses

from tasks.go1_ft_acdr import TASK as ACDR

_REWARDS = ACDR.env.rewards
TASK = dataclasses.replace(
    ACDR, name="go1_ft_acdr_liftramp",
    description="go1_ft_acdr, the failed foot's contact penalty at -1.0 ramped in over iterations 200-400",
    env=dataclasses.replace(ACDR.env, rewards=dataclasses.replace(
        _REWARDS, weights={**_REWARDS.weights, "failed_foot_contact": -1.0}, heuristic_ramp=(200, 400),
        heuristic_ramp_terms=("failed_foot_contact",))),
    train=dataclasses.replace(ACDR.train, experiment_name="go1_ft_acdr_liftramp"),
)
