"""go1_ft_paper_ramp: go1_ft_paper (Table I as printed) with its heuristic terms ramped in, from 0 at PPO iteration
100 to full weight at 300 (``RewardsCfg.heuristic_ramp``; not in the paper). A screening row of the heuristic study
(docs/reproduction.md): if the terms choose the lifted-foot gait while it forms, a gait that forms without them
and meets them later stays on four feet."""

import dataclasses

from tasks.go1_ft_paper import TASK as PAPER

TASK = dataclasses.replace(
    PAPER, name="go1_ft_paper_ramp", description="go1_ft_paper, heuristic terms ramped in over iterations 100-300",
    env=dataclasses.replace(PAPER.env, rewards=dataclasses.replace(PAPER.env.rewards, heuristic_ramp=(100, 300))),
    train=dataclasses.replace(PAPER.train, experiment_name="go1_ft_paper_ramp"),
)
