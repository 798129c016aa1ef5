"""Uneven ground: a bilinear height grid (slope, bumps, roughness)."""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class Ground:
    """Height z(x, y) on a regular grid, bilinear between nodes; flat outside the grid edge."""

    heights_m: np.ndarray  # (nx, ny)
    origin_xy_m: np.ndarray  # world position of node (0, 0)
    cell_m: float

    @staticmethod
    def generate(
        rng: np.random.Generator,
        bounds_xy_m: tuple[float, float, float, float],
        slope: tuple[float, float] = (0.0, 0.0),
        bump_amplitude_m: float = 0.0,
        bump_wavelength_m: float = 15.0,
        roughness_m: float = 0.0,
        cell_m: float = 0.5,
        base: Ground | None = None,
    ) -> Ground:
        """Slope plus random sinusoidal bumps (amplitude is the standard deviation) plus
        roughness at wavelengths of 1-3 m; `base` adds an existing height field (e.g. one
        draped under a recorded trajectory)."""
        x0, y0, x1, y1 = bounds_xy_m
        nx = int(np.ceil((x1 - x0) / cell_m)) + 2
        ny = int(np.ceil((y1 - y0) / cell_m)) + 2
        gx, gy = np.meshgrid(
            x0 + cell_m * np.arange(nx), y0 + cell_m * np.arange(ny), indexing="ij"
        )
        h = slope[0] * (gx - x0) + slope[1] * (gy - y0)
        for amp, lo, hi, k in (
            (bump_amplitude_m, 0.5, 2.0, 8),
            (roughness_m, 1.0 / bump_wavelength_m, 3.0 / bump_wavelength_m, 12),
        ):
            if amp <= 0:
                continue
            wl = bump_wavelength_m * rng.uniform(lo, hi, k)
            ang = rng.uniform(0, np.pi, k)
            ph = rng.uniform(0, 2 * np.pi, k)
            waves = sum(
                np.sin(2 * np.pi * (np.cos(a) * gx + np.sin(a) * gy) / w + p)
                for w, a, p in zip(wl, ang, ph, strict=True)
            )
            h += amp * np.sqrt(2.0 / k) * waves
        if base is not None:
            h += base.height(gx, gy)
        return Ground(h, np.array([x0, y0], dtype=float), float(cell_m))

    def __post_init__(self) -> None:
        h = self.heights_m
        # Bilinear patch coefficients per cell, h = a + b u + c v + d u v: one gather per lookup.
        a, b = h[:-1, :-1], h[1:, :-1] - h[:-1, :-1]
        c, d = h[:-1, 1:] - h[:-1, :-1], h[1:, 1:] - h[1:, :-1] - h[:-1, 1:] + h[:-1, :-1]
        self._coef = np.stack([a, b, c, d], -1).reshape(-1, 4)
        self.min_height_m, self.max_height_m = float(h.min()), float(h.max())

    def _patch(self, x: np.ndarray, y: np.ndarray):
        nx, ny = self.heights_m.shape
        u = np.clip((np.asarray(x, float) - self.origin_xy_m[0]) / self.cell_m, 0, nx - 1.000001)
        v = np.clip((np.asarray(y, float) - self.origin_xy_m[1]) / self.cell_m, 0, ny - 1.000001)
        i, j = u.astype(np.int64), v.astype(np.int64)
        k = self._coef[i * (ny - 1) + j]
        return k, u - i, v - j

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        k, fu, fv = self._patch(x, y)
        return k[..., 0] + k[..., 1] * fu + (k[..., 2] + k[..., 3] * fu) * fv

    def gradient(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k, fu, fv = self._patch(x, y)
        return (k[..., 1] + k[..., 3] * fv) / self.cell_m, (
            k[..., 2] + k[..., 3] * fu
        ) / self.cell_m

    def normal(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        gx, gy = self.gradient(x, y)
        n = np.stack([-gx, -gy, np.ones_like(gx)], -1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)
