"""go1_ft_drparam: DRParam [34], domain randomisation only: a plain MLP policy on o_t, no parameter input; otherwise go1_ft (same env, rewards and PPO settings: Table II's fair comparison)."""

import dataclasses

from tasks.go1_ft import TASK as GO1_FT

TASK = dataclasses.replace(
    GO1_FT,
    name="go1_ft_drparam",
    description="Table II baseline DRParam",
    train=dataclasses.replace(GO1_FT.train, experiment_name="go1_ft_drparam", adaptor=None),
)
