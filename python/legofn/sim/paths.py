"""Planar driving paths: polylines of aisles and turns, smoothing, speed profile and timing."""

from __future__ import annotations

import numpy as np


def line(a, b, step_m: float = 0.25) -> np.ndarray:
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(int(np.ceil(np.linalg.norm(b - a) / step_m)), 1)
    return a + np.linspace(0, 1, n + 1)[:, None] * (b - a)


def arc(center, radius_m: float, a0_rad: float, a1_rad: float, step_m: float = 0.25) -> np.ndarray:
    n = max(int(np.ceil(abs(a1_rad - a0_rad) * radius_m / step_m)), 2)
    a = np.linspace(a0_rad, a1_rad, n + 1)
    return np.asarray(center, float) + radius_m * np.stack([np.cos(a), np.sin(a)], 1)


def join(parts: list[np.ndarray]) -> np.ndarray:
    return np.concatenate(parts)


def resample(xy: np.ndarray, step_m: float) -> np.ndarray:
    """Points every step_m along the polyline (duplicates removed)."""
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-9])
    xy, s = xy[keep], np.concatenate([[0], np.cumsum(seg[seg > 1e-9])])
    q = np.arange(0, s[-1], step_m)
    return np.stack([np.interp(q, s, xy[:, 0]), np.interp(q, s, xy[:, 1])], 1)


def smooth(xy: np.ndarray, sigma_m: float, step_m: float = 0.05) -> np.ndarray:
    """Gaussian smoothing along arc length, so that corners become drivable curves."""
    p = resample(xy, step_m)
    k = int(3 * sigma_m / step_m)
    w = np.exp(-0.5 * (np.arange(-k, k + 1) * step_m / sigma_m) ** 2)
    w /= w.sum()
    pad = np.concatenate([np.repeat(p[:1], k, 0), p, np.repeat(p[-1:], k, 0)])
    return np.stack([np.convolve(pad[:, i], w, mode="valid") for i in range(2)], 1)


def add_weave(
    xy: np.ndarray, rng: np.random.Generator, amplitude_m: float, wavelength_m: float
) -> np.ndarray:
    """Smooth random lateral offsets (frequent steering corrections, as in picking work): a
    sum of sinusoids of wavelengths around wavelength_m along the arc length, std amplitude_m."""
    if amplitude_m <= 0:
        return xy
    s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    wl = wavelength_m * rng.uniform(0.6, 1.8, 6)
    ph = rng.uniform(0, 2 * np.pi, 6)
    off = np.sin(2 * np.pi * s[:, None] / wl[None] + ph[None]).sum(1)
    off *= amplitude_m / max(off.std(), 1e-9)
    taper = np.minimum(1, np.minimum(s, s[-1] - s) / wavelength_m)
    t = np.gradient(xy, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
    return xy + (taper * off)[:, None] * np.stack([-t[:, 1], t[:, 0]], 1)


def time_path(
    xy: np.ndarray,
    speed_mps: float,
    rate_hz: float = 100.0,
    lateral_accel_mps2: float = 0.4,
    accel_mps2: float = 0.5,
    stops: list[tuple[float, float]] | None = None,
    step_m: float = 0.05,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times, positions and headings sampled at rate_hz when driving xy at a speed limited by
    curvature and acceleration; `stops` are (arc length m, dwell s) pairs."""
    p = resample(xy, step_m)
    d = np.gradient(p, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    kappa = np.abs(np.gradient(heading)) / step_m
    v = np.minimum(speed_mps, np.sqrt(lateral_accel_mps2 / np.maximum(kappa, 1e-9)))
    stop_idx = [min(int(s / step_m), len(p) - 1) for s, _ in (stops or [])]
    v[0] = v[-1] = 0.0
    v[stop_idx] = 0.0
    for i in range(1, len(v)):  # accelerate at most accel_mps2
        v[i] = min(v[i], np.sqrt(v[i - 1] ** 2 + 2 * accel_mps2 * step_m))
    for i in range(len(v) - 2, -1, -1):  # brake at most accel_mps2
        v[i] = min(v[i], np.sqrt(v[i + 1] ** 2 + 2 * accel_mps2 * step_m))
    vm = np.maximum(0.5 * (v[1:] + v[:-1]), 0.02)
    t = np.concatenate([[0.0], np.cumsum(step_m / vm)])
    for (_, dur), i in zip(stops or [], stop_idx, strict=True):
        t[i:] += dur  # the vehicle stands (creeps over one 5 cm step) for dur seconds
    tq = np.arange(0, t[-1], 1.0 / rate_hz)
    idx = np.arange(len(p), dtype=float)
    u = np.interp(tq, t, idx)
    pos = np.stack([np.interp(u, idx, p[:, 0]), np.interp(u, idx, p[:, 1])], 1)
    return tq, pos, np.interp(u, idx, heading)
