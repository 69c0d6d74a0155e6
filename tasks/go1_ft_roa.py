"""go1_ft_roa: go1_ft with E_theta regularised towards E_phi (regularized online adaptation; not in FT-Net).

PPO's loss gains lambda ||E_theta(mu) - sg(E_phi(h))||^2 (``AdaptorCfg.roa_lambda``, ramped in over
``roa_ramp``): the question of issue #33 is whether a latent that the history can give closes the gap between
the deployable E_phi and the privileged E_theta(mu). lambda 1 and the ramp are our choice.
"""

import dataclasses

from tasks.go1_ft import TASK as GO1_FT

TASK = dataclasses.replace(
    GO1_FT,
    name="go1_ft_roa",
    description="go1_ft, E_theta regularised towards E_phi (ROA)",
    train=dataclasses.replace(
        GO1_FT.train, experiment_name="go1_ft_roa", cuda_graph_ppo=True,  # the regulariser lives in GraphPPO's step
        adaptor=dataclasses.replace(GO1_FT.train.adaptor, roa_lambda=1.0, roa_ramp=(200, 1000))),
)
