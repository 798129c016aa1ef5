"""Uneven ground: a bilinear height grid (slope, bumps, roughness) and ray intersection."""

from __future__ import annotations

import dataclasses

import numpy as np

# Ranges at which a ray is tested against the ground before refining the first crossing.
_MARCH_M = np.array(
    [0.3, 0.6, 1.0, 1.5, 2.2, 3.2, 4.5, 6.5, 9, 13, 18, 25, 35, 50, 70, 100, 140, 200]
)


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

    def _cell(self, x: np.ndarray, y: np.ndarray):
        nx, ny = self.heights_m.shape
        u = np.clip((x - self.origin_xy_m[0]) / self.cell_m, 0, nx - 1.000001)
        v = np.clip((y - self.origin_xy_m[1]) / self.cell_m, 0, ny - 1.000001)
        i, j = u.astype(np.int64), v.astype(np.int64)
        return i, j, u - i, v - j

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        i, j, fu, fv = self._cell(np.asarray(x, float), np.asarray(y, float))
        h = self.heights_m
        return (h[i, j] * (1 - fu) + h[i + 1, j] * fu) * (1 - fv) + (
            h[i, j + 1] * (1 - fu) + h[i + 1, j + 1] * fu
        ) * fv

    def gradient(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i, j, fu, fv = self._cell(np.asarray(x, float), np.asarray(y, float))
        h = self.heights_m
        dx = (
            (h[i + 1, j] - h[i, j]) * (1 - fv) + (h[i + 1, j + 1] - h[i, j + 1]) * fv
        ) / self.cell_m
        dy = (
            (h[i, j + 1] - h[i, j]) * (1 - fu) + (h[i + 1, j + 1] - h[i + 1, j]) * fu
        ) / self.cell_m
        return dx, dy

    def normal(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        gx, gy = self.gradient(x, y)
        n = np.stack([-gx, -gy, np.ones_like(gx)], -1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def intersect(self, origins: np.ndarray, dirs: np.ndarray, max_range_m: float) -> np.ndarray:
        """Range of the first ground crossing of each unit ray (inf if none within range).

        March over fixed ranges to bracket the first sign change of f(r) = z(r) - h(x(r), y(r)),
        refine by false position (Illinois), then polish with two Newton steps.
        """
        t = np.full(len(origins), np.inf)
        cand = np.flatnonzero(dirs[:, 2] < 0.2)
        if len(cand) == 0:
            return t
        o, d = origins[cand], dirs[cand]
        r = _MARCH_M[_MARCH_M < max_range_m]
        r = np.append(r, max_range_m)
        pts = o[:, None, :] + r[None, :, None] * d[:, None, :]
        f = pts[..., 2] - self.height(pts[..., 0], pts[..., 1])
        f0 = o[:, 2] - self.height(o[:, 0], o[:, 1])
        below = f < 0
        hit = below.any(1) & (f0 > 0)
        k = np.argmax(below, 1)[hit]
        o, d, f0 = o[hit], d[hit], f0[hit]
        rows = np.arange(len(k))
        a = np.where(k > 0, r[np.maximum(k - 1, 0)], 0.0)
        fa = np.where(k > 0, f[hit][rows, np.maximum(k - 1, 0)], f0)
        b, fb = r[k], f[hit][rows, k]

        def fn(rr: np.ndarray) -> np.ndarray:
            p = o + rr[:, None] * d
            return p[:, 2] - self.height(p[:, 0], p[:, 1])

        for _ in range(10):
            c = b - fb * (b - a) / (fb - fa)
            fc = fn(c)
            left = fc * fb < 0  # root between c and b: c replaces a
            a = np.where(left, b, a)
            fa = np.where(left, fb, fa * 0.5)  # Illinois: halve the stale end
            b, fb = c, fc
        for _ in range(2):
            p = o + b[:, None] * d
            gx, gy = self.gradient(p[:, 0], p[:, 1])
            df = d[:, 2] - gx * d[:, 0] - gy * d[:, 1]
            step = fn(b) / np.where(np.abs(df) > 1e-6, df, 1e-6)
            b = b - np.where(np.abs(step) < 0.05, step, 0.0)  # grazing rays: keep the bracket
        t[cand[hit]] = b
        return t
