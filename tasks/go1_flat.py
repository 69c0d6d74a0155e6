"""go1_flat: nominal Go1 velocity tracking on flat ground, no motor faults (the foundation task)."""

from ftnet.config import EnvCfg, TaskCfg, TrainCfg

TASK = TaskCfg(
    name="go1_flat",
    description="Go1 walking on flat ground with the non-heuristic rewards of Table I, fault free",
    env=EnvCfg(),
    train=TrainCfg(experiment_name="go1_flat", max_iterations=1500),
)
