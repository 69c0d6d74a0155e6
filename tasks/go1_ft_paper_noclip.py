"""go1_ft_paper_noclip: go1_ft_paper (Table I as printed) with the total reward not clipped at zero
(``RewardsCfg.only_positive_rewards=False``; the public third-party FT-Net implementations train this way). A
screening row of the heuristic study (docs/reproduction.md): with the clip, Table I's heuristic penalties take 99 %
of the first steps' totals to zero (docs/results/heuristic_early_objective.json); without it PPO sees the tracking
reward and the penalties side by side from the first iteration."""

import dataclasses

from tasks.go1_ft_paper import TASK as PAPER

TASK = dataclasses.replace(
    PAPER, name="go1_ft_paper_noclip", description="go1_ft_paper, total reward not clipped at zero",
    env=dataclasses.replace(PAPER.env, rewards=dataclasses.replace(PAPER.env.rewards, only_positive_rewards=False)),
    train=dataclasses.replace(PAPER.train, experiment_name="go1_ft_paper_noclip"),
)
