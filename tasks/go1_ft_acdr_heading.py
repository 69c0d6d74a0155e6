"""go1_ft_acdr_heading: go1_ft_acdr with legged_gym's heading command (``CommandsCfg.heading_command``): each world
draws a target heading and its yaw-rate command is recomputed every step from the heading error, so the policy
trains inside the loop that holds a line. Not in the paper; the one change the second screen tested against the
final deviation (FD): at 98 M steps, two seeds, it lowered the FD with the heading held by about 0.1 m and cost
recovery against go1_ft_acdr (FTL with E_phi 75 against 93.8 %, with E_theta(mu) 95.3 against 100 %), so the
recipe trains without it and Table II's protocol holds the heading instead (``python -m ftnet.eval --heading_gain
0.5``; docs/reproduction.md, the second screen and the FD decision)."""

import dataclasses

from tasks.go1_ft_acdr import TASK as ACDR

TASK = dataclasses.replace(
    ACDR, name="go1_ft_acdr_heading", description="go1_ft_acdr, trained with legged_gym's heading command",
    env=dataclasses.replace(ACDR.env, commands=dataclasses.replace(ACDR.env.commands, heading_command=True)),
    train=dataclasses.replace(ACDR.train, experiment_name="go1_ft_acdr_heading"),
)
