"""Throughput: ``python -m ftnet.perf.bench`` (the physics ceiling, ``env.step()``, training iterations, PPO alone,
trainings side by side, and the checks that each recorded graph computes what the eager code does) and the GPU
profile of an iteration (``profiling``). May import every layer but ``viewer``."""
