"""Least-squares alignment of two point sets (Umeyama 1991), for ATE with SE(3) or Sim(3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from legofn.errors import InputError


@dataclass(frozen=True)
class Similarity:
    """x_target = scale * R x_source + t."""

    R: np.ndarray
    t: np.ndarray
    scale: float = 1.0

    @classmethod
    def identity(cls) -> Similarity:
        return cls(np.eye(3), np.zeros(3), 1.0)

    def apply(self, points: np.ndarray) -> np.ndarray:
        return self.scale * points @ self.R.T + self.t


def umeyama(source: np.ndarray, target: np.ndarray, with_scale: bool = False) -> Similarity:
    """The similarity (or rigid motion) minimising sum ||target_i - (s R source_i + t)||^2.

    Closed form of Umeyama (1991): SVD of the cross-covariance, with the sign of the smallest
    singular direction flipped when needed so that R is a rotation, not a reflection.
    """
    source = np.asarray(source, dtype=float)
    target = np.asarray(target, dtype=float)
    if source.shape != target.shape or source.ndim != 2 or source.shape[1] != 3:
        raise ValueError(f"alignment needs two (N, 3) arrays, got {source.shape}, {target.shape}")
    if len(source) < 3:
        raise InputError(None, f"alignment needs at least 3 matched positions, got {len(source)}")
    mu_s = source.mean(axis=0)
    mu_t = target.mean(axis=0)
    src = source - mu_s
    tgt = target - mu_t
    var_s = float(np.mean(np.sum(src**2, axis=1)))
    if var_s < 1e-12:
        raise InputError(None, "alignment is undefined: the estimated trajectory does not move")
    cov = tgt.T @ src / len(source)
    U, D, Vt = np.linalg.svd(cov)
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0.0:
        S[2, 2] = -1.0
    R = U @ S @ Vt
    scale = float(np.trace(np.diag(D) @ S) / var_s) if with_scale else 1.0
    t = mu_t - scale * R @ mu_s
    return Similarity(R, t, scale)
