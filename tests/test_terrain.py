"""Terrain and the 187-point height map against analytic heights; spawn and border; MuJoCo's hfield agrees."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
import torch

from ftnet.config import TerrainCfg
from ftnet.envs.terrain import Terrain, height_map, height_map_points


def test_height_map_grid():
    p = height_map_points()
    assert p.shape == (187, 2)
    assert torch.allclose(p[0], torch.tensor([-0.8, -0.5])) and torch.allclose(p[-1], torch.tensor([0.8, 0.5]))
    assert torch.allclose(p[1] - p[0], torch.tensor([0.0, 0.1]))  # 11 y values per x
    assert torch.allclose(p[11] - p[0], torch.tensor([0.1, 0.0]))


@pytest.mark.parametrize("yaw", [0.0, math.pi / 2, 0.6])
def test_height_map_of_an_inclined_plane(yaw):
    """slope terrain: h = 0.15 |x|. With the base at (3, 1, 0.5) (on the x > 0 side, points never cross x = 0),
    the map at body point (px, py) is 0.15 (3 + cos(yaw) px - sin(yaw) py) - 0.5."""
    terrain = Terrain(TerrainCfg(kind="slope", slope=0.15, size=(12.0, 8.0)))
    pts = height_map_points()
    base = torch.tensor([[3.0, 1.0, 0.5]])
    got = height_map(terrain, base, torch.tensor([yaw]), pts)[0]
    expect = 0.15 * (3.0 + math.cos(yaw) * pts[:, 0] - math.sin(yaw) * pts[:, 1]) - 0.5
    assert torch.allclose(got, expect, atol=1e-3)


def test_height_map_rotates_with_yaw():
    """Turning the base by 90 degrees on the slope turns the map's x gradient into its y gradient."""
    terrain = Terrain(TerrainCfg(kind="slope", slope=0.15, size=(12.0, 8.0)))
    pts = height_map_points()
    base = torch.tensor([[3.0, 0.0, 0.5], [3.0, 0.0, 0.5]])
    hm = height_map(terrain, base, torch.tensor([0.0, math.pi / 2]), pts).reshape(2, 17, 11)
    # yaw 0: heights grow along body x (0.015 per 0.1 m), not along y
    assert hm[0, 1, 5] - hm[0, 0, 5] == pytest.approx(0.015, abs=1e-4)
    assert hm[0, 8, 1] - hm[0, 8, 0] == pytest.approx(0.0, abs=1e-5)
    # yaw 90 deg: body +y points to world -x, so heights fall along body y and are constant along body x
    assert hm[1, 8, 1] - hm[1, 8, 0] == pytest.approx(-0.015, abs=1e-4)
    assert hm[1, 1, 5] - hm[1, 0, 5] == pytest.approx(0.0, abs=1e-5)


def test_undulation_range_and_mujoco_hfield_agree():
    cfg = TerrainCfg(kind="undulating", size=(6.0, 4.0), undulation=0.05)
    terrain = Terrain(cfg)
    assert terrain.heights.min() >= -0.05 and terrain.heights.max() <= 0.05
    assert terrain.heights.std() > 0.01
    spec = mujoco.MjSpec()
    terrain.add_to_spec(spec)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    rng = np.random.default_rng(1)
    for _ in range(20):  # at grid vertices the triangulated MuJoCo surface equals the grid heights
        j, i = rng.integers(0, terrain.ncol), rng.integers(0, terrain.nrow)
        x, y = -terrain.half_x + j * cfg.resolution, -terrain.half_y + i * cfg.resolution
        geomid = np.zeros(1, np.int32)
        dist = mujoco.mj_ray(m, d, np.array([x, y, 1.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geomid)
        h = terrain.height_at(torch.tensor([[x, y]], dtype=torch.float32)).item()
        assert 1.0 - dist == pytest.approx(h, abs=1e-4)


@pytest.mark.parametrize("kind", ["slope", "cobble", "steps"])
def test_evaluation_terrains(kind):
    t = Terrain(TerrainCfg(kind=kind, size=(4.0, 4.0), slope=0.1, cobble_height=0.04, step_height=0.05,
                           step_width=0.4))
    h = t.heights
    if kind == "slope":  # 0.1 |x|: 0.2 m at the edges, 0 in the middle
        assert h.max() == pytest.approx(0.2, abs=1e-5) and h.min() == pytest.approx(0.0, abs=1e-6)
    elif kind == "cobble":
        assert 0.0 <= h.min() and h.max() <= 0.04 and len(np.unique(h)) > 50
    else:  # rings of 0.4 m rising 5 cm: 2 m / 0.4 m = 5 rings out to the edge
        assert sorted(np.unique(np.round(h.astype(float), 4))) == pytest.approx([0.0, 0.05, 0.1, 0.15, 0.2, 0.25])


def test_spawn_follows_terrain_and_border_ends_episode(ft_task):
    from ftnet.envs.env import Go1Env

    cfg = dataclasses.replace(ft_task.env, num_envs=4, terrain=dataclasses.replace(
        ft_task.env.terrain, kind="steps", size=(10.0, 10.0), step_height=0.1, step_width=0.5))
    env = Go1Env(cfg, "cpu")
    assert env.base_pos[:, :2].std(dim=0).min() > 0.5  # spread over the terrain (spawn box +-3 m)
    # spawn height: the highest ground under the trunk footprint + 0.34 m, so at least 0.34 m above the ground
    assert torch.all(env.base_height >= cfg.init.base_height - 1e-5)
    assert torch.all(env.base_height <= cfg.init.base_height + 0.1 + 1e-5)  # at most one step higher
    assert torch.all(env.terrain.inside(env.base_pos[:, :2]))
    env.sim.qpos[0, 0] = 4.5  # into the 1 m border band
    _, _, dones, extras = env.step(torch.zeros(4, 12))
    assert bool(dones[0]) and bool(extras["time_outs"][0])
    assert float(extras["log"]["Episode_Termination/out_of_terrain"]) > 0.0


def test_contact_overflow_is_reported(ft_task):
    from ftnet.envs.env import Go1Env

    cfg = dataclasses.replace(ft_task.env, num_envs=2, sim=dataclasses.replace(ft_task.env.sim, nconmax=1))
    env = Go1Env(cfg, "cpu")
    env.sim.m.opt.warn_overflow = 0  # silence mujoco_warp's own print; the env still sees the flag
    for _ in range(20):
        _, _, _, extras = env.step(torch.zeros(2, 12))
    assert float(extras["log"]["Sim/overflow_worlds"]) == 2.0
    # a world whose solver only stopped at its iteration limit is not a buffer overflow; a narrowphase one is
    from ftnet.envs.sim import SOLVER_LIMITS
    import mujoco_warp as mjw

    env.sim.overflow.copy_(torch.tensor([SOLVER_LIMITS, int(mjw.OverflowType.NARROWPHASE)], dtype=torch.int32))
    log = dict(zip(env._log_keys, env._log_finished_episodes(torch.zeros(2, dtype=torch.bool)).tolist()))
    assert log["Sim/overflow_worlds"] == 1.0
    assert log["Sim/solver_limit_worlds"] == 1.0
