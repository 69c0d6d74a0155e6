"""go1_ft_zoo: go1_ft trained on the fault zoo (not in the paper; docs/faults.md): every episode's failure is drawn
from a mixture of kinds instead of Eq. 8 alone. Half stay the paper's weak motor (Eq. 8 on one joint), so the
paper's case keeps its share of the data; the rest are locked joints, whole legs and pairs of legs at Eq. 8's
alpha, intermittent motors and encoder faults, each with the onset rule of Sec. III-B (at the start, never, or at
a uniform moment). mu's motor strengths say what the drives deliver (0 while locked or cut out); an encoder fault
is visible to E_phi's history only."""

import dataclasses

from tasks.go1_ft import TASK as FT

KINDS = {
    "weak": 0.5,  # Eq. 8 on one joint (the paper)
    "lock": 0.1,  # one joint jammed at its angle at the onset
    "leg": 0.1,  # hip, thigh and calf of one leg at one Eq. 8 alpha
    "two_legs": 0.05,  # a front and a rear leg at one Eq. 8 alpha (mostly not survivable when severe: kept rare)
    "intermittent": 0.1,  # one motor cutting out, periodically or at random, every 0.2-1 s
    "encoder_stuck": 0.05, "encoder_bias": 0.05, "encoder_noise": 0.05,  # one joint's encoder
}

TASK = dataclasses.replace(
    FT, name="go1_ft_zoo", description="go1_ft with the fault zoo's kinds sampled in training",
    env=dataclasses.replace(FT.env, faults=dataclasses.replace(FT.env.faults, kinds=KINDS)),
    train=dataclasses.replace(FT.train, experiment_name="go1_ft_zoo"),
)
