"""go1_ft_netparam: NetParam [35]: the raw privileged parameters mu fed to the policy with o_t, no encoder; otherwise go1_ft (same env, rewards and PPO settings: Table II's fair comparison)."""

import dataclasses

from tasks.go1_ft import TASK as GO1_FT

TASK = dataclasses.replace(
    GO1_FT,
    name="go1_ft_netparam",
    description="Table II baseline NetParam",
    train=dataclasses.replace(GO1_FT.train, experiment_name="go1_ft_netparam", adaptor=None, actor_obs_groups=("policy", "privileged")),
)
