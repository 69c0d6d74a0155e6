"""Learning: FT-Net's PPO with the privileged encoder E_theta and the concurrent adaptor E_phi (``runner``), PPO's
mini-batch step as one CUDA graph (``ppo``), the rollout recorded as one graph (``rollout``) and the networks
(``models``). It reaches the environment only through rsl-rl's ``VecEnv`` interface: nothing here imports
``ftnet.envs``, ``evaluation``, ``perf`` or ``viewer``."""
