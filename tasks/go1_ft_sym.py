"""go1_ft_sym: go1_ft with left-right mirror data augmentation (ftnet.symmetry), not in the paper: the policy trained
without it walks on three legs after an FL, RR or RL calf failure and never after an FR one (docs/results/table2.md)."""

import dataclasses

from tasks.go1_ft import TASK as GO1_FT

TASK = dataclasses.replace(
    GO1_FT,
    name="go1_ft_sym",
    description="go1_ft with mirror-symmetry augmentation",
    train=dataclasses.replace(GO1_FT.train, experiment_name="go1_ft_sym", symmetry=True),
)
