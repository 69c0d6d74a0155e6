"""go1_ft_8192: go1_ft at 8192 worlds x 1000 PPO iterations (the paper's 197 M env steps) with the update schedule of
4096 x 2000: 8 PPO mini-batches instead of 4 (and 8 for E_phi's concurrent regression), so each mini-batch holds
8192 x 24 / 8 = 24,576 samples, as go1_ft's 4096 x 24 / 4, and the whole training takes 1000 x 5 x 8 = 40,000
gradient steps, as 2000 x 5 x 4. Not in the paper: measured on an H100, 8192 x 1000 with 4 mini-batches fits the
budget in 8.3 minutes but learns less per sample than 4096 x 2000, which takes about 11 (docs/benchmarks.md);
this asks whether the learning, not the sample count, was what 8192 worlds lost."""

import dataclasses

from tasks.go1_ft import TASK as GO1_FT

TASK = dataclasses.replace(
    GO1_FT,
    name="go1_ft_8192",
    description="go1_ft, 8192 worlds x 1000 iterations, 4096 x 2000's mini-batch size and gradient steps",
    env=dataclasses.replace(GO1_FT.env, num_envs=8192),
    train=dataclasses.replace(
        GO1_FT.train,
        experiment_name="go1_ft_8192",
        max_iterations=1000,
        ppo=dataclasses.replace(GO1_FT.train.ppo, num_mini_batches=8),
        adaptor=dataclasses.replace(GO1_FT.train.adaptor, mini_batches=8),
    ),
)
