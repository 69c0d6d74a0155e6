"""The environment: :class:`ftnet.envs.env.Go1Env`, an rsl-rl ``VecEnv`` over mujoco_warp, and what it is made of
(the simulator, scene and terrain, motor faults, observations and their layout, rewards and heuristics, randomisation,
the Go1's constants). Imports nothing from ``learning``, ``evaluation``, ``perf`` or ``viewer``; from the top level,
only ``config`` and ``capture``. Importing this package loads nothing: ``go1``, ``layout`` and ``math`` need neither
warp nor mujoco."""
