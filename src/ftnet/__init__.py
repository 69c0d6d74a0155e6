"""ftnet: an open implementation of FT-Net (Luo, Xiao, Lu) for the Unitree Go1 on rsl-rl and mujoco-warp."""

__version__ = "0.1.0"
