"""go1_ft_noheur: go1_ft with the heuristic variant "none" of Sec. IV-E, the baseline [29]: Table I without the heuristic terms."""

import dataclasses

from tasks.go1_ft import TASK as GO1_FT

TASK = dataclasses.replace(
    GO1_FT,
    name="go1_ft_noheur",
    description="go1_ft, heuristics: none",
    env=dataclasses.replace(GO1_FT.env, rewards=dataclasses.replace(GO1_FT.env.rewards, heuristics="none")),
    train=dataclasses.replace(GO1_FT.train, experiment_name="go1_ft_noheur"),
)
