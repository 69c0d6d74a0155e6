"""go1_ft_acdr: go1_ft with the heuristic variant "acdr" of Sec. IV-E, ACDR [8]: a constant penalty while a fault is active."""

import dataclasses

from tasks.go1_ft import TASK as GO1_FT

TASK = dataclasses.replace(
    GO1_FT,
    name="go1_ft_acdr",
    description="go1_ft, heuristics: acdr",
    env=dataclasses.replace(GO1_FT.env, rewards=dataclasses.replace(GO1_FT.env.rewards, heuristics="acdr")),
    train=dataclasses.replace(GO1_FT.train, experiment_name="go1_ft_acdr"),
)
