"""go1_ft_encnetparam: EncNetParam [17], [18]: encoder E_theta first, then the adaptor E_phi trained offline on the frozen policy (two-phase RMA); otherwise go1_ft (same env, rewards and PPO settings: Table II's fair comparison)."""

import dataclasses

from tasks.go1_ft import TASK as GO1_FT
from ftnet.config import AdaptorCfg

TASK = dataclasses.replace(
    GO1_FT,
    name="go1_ft_encnetparam",
    description="Table II baseline EncNetParam",
    train=dataclasses.replace(GO1_FT.train, experiment_name="go1_ft_encnetparam", adaptor=AdaptorCfg(schedule="after", after_iterations=200)),
)
