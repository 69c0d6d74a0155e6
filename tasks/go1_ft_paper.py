"""go1_ft_paper: go1_ft with Table I's heuristic terms and weights exactly as printed (VHIP angle -0.015, VHIP
acceleration squared -0.01, support-polygon distance -0.01; Sec. III-A.2), so the paper's setting stays one command
away whatever go1_ft's recipe becomes."""

import dataclasses

from tasks.go1_ft import TASK as GO1_FT

TASK = dataclasses.replace(
    GO1_FT,
    name="go1_ft_paper",
    description="go1_ft, heuristics: Table I as printed",
    env=dataclasses.replace(GO1_FT.env, rewards=dataclasses.replace(GO1_FT.env.rewards, heuristics="ftnet_paper")),
    train=dataclasses.replace(GO1_FT.train, experiment_name="go1_ft_paper"),
)
