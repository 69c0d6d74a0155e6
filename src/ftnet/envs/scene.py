"""The MuJoCo scene: the Go1 MJCF plus the ground, compiled to an ``mujoco.MjModel``.

The ground is a geom named ``floor`` (contype 1, conaffinity 0: it collides with the robot's geoms only): a plane,
or a heightfield from :mod:`ftnet.envs.terrain`, so sensors and contact logic are the same on every terrain.
"""

from __future__ import annotations

import mujoco

from ftnet.envs import go1
from ftnet.envs.terrain import Terrain

FLOOR_FRICTION = 0.5
"""Ground friction; MuJoCo takes the larger of the two geoms' frictions, so the feet's 1.0 applies on the feet."""


def load_go1_spec() -> mujoco.MjSpec:
    """The robot alone, as an editable spec."""
    return mujoco.MjSpec.from_file(str(go1.MJCF_PATH))


def add_ground(spec: mujoco.MjSpec, terrain: Terrain) -> None:
    """Add the ground geom ``floor`` of ``terrain`` and a light."""
    spec.worldbody.add_light(pos=[0.0, 0.0, 3.0], dir=[0.0, 0.0, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    terrain.add_to_spec(
        spec,
        contype=1,
        conaffinity=0,
        condim=3,
        friction=[FLOOR_FRICTION, 0.005, 0.0001],
        rgba=[0.55, 0.6, 0.55, 1.0],
    )


def build_scene(terrain: Terrain) -> mujoco.MjModel:
    """The Go1 on ``terrain``, with a ``home`` keyframe at the default standing pose."""
    spec = load_go1_spec()
    add_ground(spec, terrain)
    spec.add_key(name="home", qpos=[0.0, 0.0, go1.INIT_BASE_HEIGHT, 1.0, 0.0, 0.0, 0.0, *go1.DEFAULT_JOINT_POS])
    return spec.compile()
