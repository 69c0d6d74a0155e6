"""Terrain: heightfields generated with numpy, shared by all worlds, and the 187-point height map.

Training terrain (paper Sec. IV): random uniform undulation in [-5, 5] cm. Evaluation terrains for the robustness
tests (Sec. IV-D, Fig. 8): slopes, rough "cobble" ground and steps. A terrain is a regular grid of heights
``heights[i, j]`` at x = -half_x + j * resolution, y = -half_y + i * resolution (rows along y, as MuJoCo stores
hfield data). In MuJoCo it becomes an hfield geom named ``floor``; on the device, heights are sampled from the
same grid by bilinear interpolation (exact on planar pieces such as slopes, and within the cell-scale difference of
MuJoCo's triangulation elsewhere).

The height map (privileged, Sec. III-A): 187 points on a 17 x 11 grid, x in [-0.8, 0.8] m, y in [-0.5, 0.5] m,
0.1 m apart, in the base yaw frame; each value is the terrain height there minus the base height (m), clipped to
[-1, 1].
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import torch

from ftnet.config import TerrainCfg

class Terrain:
    """A generated terrain and its device-side sampler."""

    def __init__(self, cfg: TerrainCfg, device: str | torch.device = "cpu") -> None:
        self.cfg = cfg
        self.device = torch.device(device)
        self.is_flat = cfg.kind == "flat"
        self.half_x, self.half_y = cfg.size[0] / 2.0, cfg.size[1] / 2.0
        self.resolution = cfg.resolution
        self.heights = np.zeros((2, 2), dtype=np.float32) if self.is_flat else generate_heights(cfg)
        self.nrow, self.ncol = self.heights.shape
        self._heights_t = torch.as_tensor(self.heights, device=self.device)

    # --- MuJoCo -------------------------------------------------------------------------------------------------
    def add_to_spec(self, spec: mujoco.MjSpec, **geom_kwargs) -> None:
        """Add the ground as a geom named ``floor``: a plane, or an hfield with this terrain's heights."""
        if self.is_flat:
            spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 0.05],
                                    **geom_kwargs)
            return
        h = self.heights.astype(np.float64)
        lo, hi = float(h.min()), float(h.max())
        span = max(hi - lo, 1e-6)
        spec.add_hfield(
            name="terrain",
            size=[self.half_x, self.half_y, span, 0.5],
            nrow=self.nrow,
            ncol=self.ncol,
            userdata=((h - lo) / span).ravel().tolist(),
        )
        spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="terrain",
                                pos=[0.0, 0.0, lo], **geom_kwargs)

    # --- device sampling ----------------------------------------------------------------------------------------
    def height_at(self, xy: torch.Tensor) -> torch.Tensor:
        """Terrain height (m) at world points xy (..., 2), bilinear in the grid; the edge value outside it."""
        if self.is_flat:
            return torch.zeros(xy.shape[:-1], device=xy.device)
        xy = torch.nan_to_num(xy, nan=0.0, posinf=0.0, neginf=0.0)  # a blown-up world must not index outside
        fx = ((xy[..., 0] + self.half_x) / self.resolution).clamp(0.0, self.ncol - 1.000001)
        fy = ((xy[..., 1] + self.half_y) / self.resolution).clamp(0.0, self.nrow - 1.000001)
        j0, i0 = fx.floor().long(), fy.floor().long()
        tx, ty = fx - j0, fy - i0
        flat = self._heights_t.reshape(-1)
        idx = i0 * self.ncol + j0
        h00, h01 = flat[idx], flat[idx + 1]
        h10, h11 = flat[idx + self.ncol], flat[idx + self.ncol + 1]
        return (h00 * (1 - tx) + h01 * tx) * (1 - ty) + (h10 * (1 - tx) + h11 * tx) * ty

    def inside(self, xy: torch.Tensor) -> torch.Tensor:
        """Whether points (..., 2) are inside the terrain, away from its border band (always, on flat ground)."""
        if self.is_flat:
            return torch.ones(xy.shape[:-1], dtype=torch.bool, device=xy.device)
        b = self.cfg.border
        return (xy[..., 0].abs() < self.half_x - b) & (xy[..., 1].abs() < self.half_y - b)

    def spawn_extent(self) -> tuple[float, float]:
        """Half extents (m) of the region where robots are placed at reset."""
        if self.is_flat:
            return 0.0, 0.0
        b = self.cfg.border + 1.0
        return max(self.half_x - b, 0.0), max(self.half_y - b, 0.0)


HEIGHT_MAP_X = torch.linspace(-0.8, 0.8, 17)
HEIGHT_MAP_Y = torch.linspace(-0.5, 0.5, 11)
HEIGHT_MAP_DIM = 187


def height_map_points(device: str | torch.device = "cpu") -> torch.Tensor:
    """The 187 sample points (187, 2) in the base yaw frame, x-major (17 x values, each with 11 y values)."""
    gx, gy = torch.meshgrid(HEIGHT_MAP_X, HEIGHT_MAP_Y, indexing="ij")
    return torch.stack([gx.reshape(-1), gy.reshape(-1)], dim=-1).to(device)


def heights_around(terrain: Terrain, base_xy: torch.Tensor, yaw: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Terrain heights (N, P) at ``points`` (P, 2) of the base yaw frame, rotated by yaw (N,) about base_xy (N, 2)."""
    c, s = torch.cos(yaw).unsqueeze(1), torch.sin(yaw).unsqueeze(1)
    px, py = points[:, 0].unsqueeze(0), points[:, 1].unsqueeze(0)
    world = torch.stack([base_xy[:, :1] + c * px - s * py, base_xy[:, 1:2] + s * px + c * py], dim=-1)
    return terrain.height_at(world)


def height_map(terrain: Terrain, base_pos: torch.Tensor, yaw: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """The height map (N, 187): terrain heights at ``points`` (the 187 grid points) in the base yaw frame,
    relative to the base height (N,) of ``base_pos`` (N, 3), clipped to [-1, 1] m."""
    return torch.clamp(heights_around(terrain, base_pos[:, :2], yaw, points) - base_pos[:, 2:3], -1.0, 1.0)


# --- generators --------------------------------------------------------------------------------------------------
def _grid(cfg: TerrainCfg) -> tuple[np.ndarray, np.ndarray]:
    ncol = int(round(cfg.size[0] / cfg.resolution)) + 1
    nrow = int(round(cfg.size[1] / cfg.resolution)) + 1
    x = -cfg.size[0] / 2 + cfg.resolution * np.arange(ncol)
    y = -cfg.size[1] / 2 + cfg.resolution * np.arange(nrow)
    return np.meshgrid(x, y, indexing="xy")  # (nrow, ncol) each


def generate_heights(cfg: TerrainCfg) -> np.ndarray:
    """The (nrow, ncol) height grid (m) of a non-flat terrain."""
    x, y = _grid(cfg)
    rng = np.random.default_rng(cfg.seed)
    if cfg.kind == "undulating":
        nx = int(math.ceil(cfg.size[0] / cfg.undulation_cell)) + 1
        ny = int(math.ceil(cfg.size[1] / cfg.undulation_cell)) + 1
        coarse = rng.uniform(-cfg.undulation, cfg.undulation, size=(ny, nx))
        fx = (x + cfg.size[0] / 2) / cfg.undulation_cell
        fy = (y + cfg.size[1] / 2) / cfg.undulation_cell
        j0 = np.clip(np.floor(fx).astype(int), 0, nx - 2)
        i0 = np.clip(np.floor(fy).astype(int), 0, ny - 2)
        tx, ty = fx - j0, fy - i0
        h = (coarse[i0, j0] * (1 - tx) + coarse[i0, j0 + 1] * tx) * (1 - ty) + (
            coarse[i0 + 1, j0] * (1 - tx) + coarse[i0 + 1, j0 + 1] * tx
        ) * ty
    elif cfg.kind == "slope":
        h = cfg.slope * np.abs(x)
    elif cfg.kind == "cobble":
        ix = np.floor((x + cfg.size[0] / 2) / cfg.cobble_size).astype(int)
        iy = np.floor((y + cfg.size[1] / 2) / cfg.cobble_size).astype(int)
        stones = rng.uniform(0.0, cfg.cobble_height, size=(iy.max() + 1, ix.max() + 1))
        h = stones[iy, ix]
    elif cfg.kind == "steps":
        ring = np.floor(np.maximum(np.abs(x), np.abs(y)) / cfg.step_width)
        h = cfg.step_height * ring
    else:
        raise ValueError(f"unknown terrain kind {cfg.kind!r}")
    return h.astype(np.float32)
