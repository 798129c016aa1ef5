"""Uneven ground: a bilinear height grid (slope, bumps, roughness) and ray intersection."""

from __future__ import annotations

import dataclasses

import numpy as np

# Samples per ray over the range bracket where it can meet the ground.
_MARCH_SAMPLES = 10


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

    def _f(self, o: np.ndarray, d: np.ndarray, r: np.ndarray) -> np.ndarray:
        p = o + r[:, None] * d
        return p[:, 2] - self.height(p[:, 0], p[:, 1])

    def _newton(self, o: np.ndarray, d: np.ndarray, r: np.ndarray, steps: int) -> np.ndarray:
        for _ in range(steps):
            p = o + r[:, None] * d
            gx, gy = self.gradient(p[:, 0], p[:, 1])
            df = d[:, 2] - gx * d[:, 0] - gy * d[:, 1]
            step = (p[:, 2] - self.height(p[:, 0], p[:, 1])) / np.where(
                np.abs(df) > 1e-6, df, -1e-6
            )
            r = r - np.clip(step, -0.5, 0.5)
        return r

    def intersect(self, origins: np.ndarray, dirs: np.ndarray, max_range_m: float) -> np.ndarray:
        """Range of the first ground crossing of each unit ray (inf if none within range).

        A ray can cross the ground only between the ranges where it passes the highest and the
        lowest ground height; march over that bracket to find the first sign change of
        f(r) = z(r) - h(x(r), y(r)), refine by false position (Illinois), polish with Newton.
        """
        t = np.full(len(origins), np.inf)
        dz = dirs[:, 2]
        oz = origins[:, 2]
        with np.errstate(divide="ignore"):
            inv = np.where(dz < -1e-9, -1.0 / np.minimum(dz, -1e-9), np.inf)
        hi, lo = (
            self.max_height_m + 1e-3,
            self.min_height_m - 1e-3,
        )  # strict brackets on flat ground
        r_a = np.where(oz > hi, (oz - hi) * inv, 0.0)
        r_b = np.where(dz < -1e-9, (oz - lo) * inv, max_range_m)
        r_b = np.minimum(r_b, max_range_m)
        cand = np.flatnonzero(r_a < r_b)
        if len(cand) == 0:
            return t
        o, d = origins[cand], dirs[cand]
        r = r_a[cand, None] + (r_b - r_a)[cand, None] * np.linspace(0, 1, _MARCH_SAMPLES)[None]
        pts = o[:, None, :] + r[..., None] * d[:, None, :]
        f = pts[..., 2] - self.height(pts[..., 0], pts[..., 1])
        below = f < 0
        hit = below.any(1) & (f[:, 0] >= 0)
        k = np.argmax(below, 1)[hit]
        o, d, r, f = o[hit], d[hit], r[hit], f[hit]
        rows = np.arange(len(k))
        a, fa = r[rows, k - 1], f[rows, k - 1]
        b, fb = r[rows, k], f[rows, k]
        for _ in range(6):
            c = b - fb * (b - a) / np.where(fb != fa, fb - fa, 1e-12)
            fc = self._f(o, d, c)
            left = fc * fb < 0  # root between c and b: c replaces a
            a = np.where(left, b, a)
            fa = np.where(left, fb, fa * 0.5)  # Illinois: halve the stale end
            b, fb = c, fc
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        t[cand[hit]] = np.clip(self._newton(o, d, b, 2), lo, hi)
        return t
