"""go1_ft_gcpo: go1_ft with the heuristic variant "gcpo" of Sec. IV-E, GCPO [25]: recovery encouraged by a ||ZMP - COM|| penalty."""

import dataclasses

from tasks.go1_ft import TASK as GO1_FT

TASK = dataclasses.replace(
    GO1_FT,
    name="go1_ft_gcpo",
    description="go1_ft, heuristics: gcpo",
    env=dataclasses.replace(GO1_FT.env, rewards=dataclasses.replace(GO1_FT.env.rewards, heuristics="gcpo")),
    train=dataclasses.replace(GO1_FT.train, experiment_name="go1_ft_gcpo"),
)
