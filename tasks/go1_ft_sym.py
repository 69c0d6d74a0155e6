"""go1_ft_sym: go1_ft with left-right mirror data augmentation (ftnet.envs.symmetry), not in the paper: the policy trained
without it walks on three legs after an FL, RR or RL calf failure and never after an FR one (docs/reproduction.md).
As a 614 k-step fine-tune of that policy it did not help (it lost FL instead of gaining FR: docs/reproduction.md); training
from the start with it is untried."""

import dataclasses

from tasks.go1_ft import TASK as GO1_FT

TASK = dataclasses.replace(
    GO1_FT,
    name="go1_ft_sym",
    description="go1_ft with mirror-symmetry augmentation",
    train=dataclasses.replace(GO1_FT.train, experiment_name="go1_ft_sym", symmetry=True),
)
