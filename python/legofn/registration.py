"""Scan registration: ICP, point-to-plane ICP, GICP, Faster_GICP, NDT and the paper's `fn`.

>>> result = align(source, target, method="fn", init=T_guess)
>>> source_in_target = source @ result.T_target_source[:3, :3].T + result.T_target_source[:3, 3]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from legofn.errors import InputError

METHODS = ("icp", "plane_icp", "gicp", "faster_gicp", "ndt", "fn")

# Method-specific options accepted as keyword arguments, by the options struct that holds them.
_FASTER_GICP_KEYS = ("sigma", "sigma_d", "min_kept_fraction")
_NDT_KEYS = (
    "resolution_m",
    "min_points_per_cell",
    "outlier_ratio",
    "max_step_m",
    "max_line_search_steps",
    "neighbor_cells",
)
_FN_KEYS = ("gicp_polish",)
_GENERAL_KEYS = ("num_neighbors", "translation_eps_m", "rotation_eps_rad")


class RegistrationInputError(InputError, ValueError):
    """Unusable input to align(): an InputError that is also a ValueError."""


@dataclass(frozen=True)
class Result:
    T_target_source: np.ndarray  # 4 x 4, maps source points into the target frame
    converged: bool
    iterations: int
    num_inliers: int  # source points within max_correspondence_distance after alignment
    fitness: float  # mean squared inlier distance, m^2
    information: np.ndarray  # 6 x 6 from the final Hessian, (rx, ry, rz, tx, ty, tz)


def _points(name: str, cloud: ArrayLike) -> np.ndarray:
    try:
        a = np.ascontiguousarray(cloud, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise RegistrationInputError(None, f"{name} is not a numeric array: {e}") from None
    if a.ndim != 2 or a.shape[1] != 3:
        raise RegistrationInputError(None, f"{name} must be N x 3, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise RegistrationInputError(None, f"{name} contains NaN or infinite coordinates")
    return a


def _options(
    init: ArrayLike | None,
    num_threads: int | None,
    downsampling_resolution: float | None,
    max_correspondence_distance: float | None,
    max_iterations: int | None,
    seed: int | None,
    method_options: dict[str, Any],
):
    from legofn import _core

    # Arguments left at None keep the C++ defaults (RegistrationOptions), defined only there.
    o = _core.RegistrationOptions()
    if init is not None:
        T = np.asarray(init, dtype=np.float64)
        if T.shape != (4, 4) or not np.isfinite(T).all():
            raise RegistrationInputError(None, f"init must be a finite 4 x 4 matrix, got {T.shape}")
        o.T_target_source_guess = T
    if num_threads is not None:
        o.num_threads = int(num_threads)
    if downsampling_resolution is not None:
        o.downsampling_resolution_m = float(downsampling_resolution)
    if max_correspondence_distance is not None:
        o.max_correspondence_distance_m = float(max_correspondence_distance)
    if max_iterations is not None:
        o.max_iterations = int(max_iterations)
    if seed is not None:
        o.seed = int(seed)
    faster, ndt, fn = o.faster_gicp, o.ndt, o.fn
    for key, value in method_options.items():
        if key in _FASTER_GICP_KEYS:
            setattr(faster, key, value)
        elif key in _NDT_KEYS:
            setattr(ndt, key, value)
        elif key in _FN_KEYS:
            setattr(fn, key, value)
        elif key in _GENERAL_KEYS:
            setattr(o, key, value)
        else:
            known = ", ".join(_FASTER_GICP_KEYS + _NDT_KEYS + _FN_KEYS + _GENERAL_KEYS)
            raise RegistrationInputError(None, f"unknown option '{key}' (known: {known})")
    o.faster_gicp, o.ndt, o.fn = faster, ndt, fn
    return o


def align(
    source: ArrayLike,
    target: ArrayLike,
    method: str = "fn",
    init: ArrayLike | None = None,
    num_threads: int | None = None,
    downsampling_resolution: float | None = None,
    max_correspondence_distance: float | None = None,
    max_iterations: int | None = None,
    seed: int | None = None,
    **method_options: Any,
) -> Result:
    """Registers source (N x 3, metres) onto target; `init` is the guess of T_target_source.

    Options left at None take the C++ defaults (legofn::registration::RegistrationOptions:
    1 thread, 0.25 m voxels, 1 m correspondences, 64 iterations, seed 42).

    `method` is one of METHODS. Method options go as keywords: sigma, sigma_d,
    min_kept_fraction (faster_gicp, fn); resolution_m, min_points_per_cell, outlier_ratio,
    max_step_m, max_line_search_steps, neighbor_cells (ndt, fn); gicp_polish (fn: False
    returns NDT's result, the paper's fn exactly; True, the default, polishes it with GICP on
    every source point, see docs/benchmarks.md); num_neighbors,
    translation_eps_m, rotation_eps_rad. Raises RegistrationInputError (a ValueError) for
    unusable input.
    """
    from legofn import _core

    if method not in METHODS:
        raise RegistrationInputError(
            None, f"unknown method '{method}' (expected one of {', '.join(METHODS)})"
        )
    src, tgt = _points("source", source), _points("target", target)
    options = _options(
        init,
        num_threads,
        downsampling_resolution,
        max_correspondence_distance,
        max_iterations,
        seed,
        method_options,
    )
    try:
        r = _core.registration_align(src, tgt, method, options)
    except ValueError as e:  # the core's InvalidInput
        raise RegistrationInputError(None, str(e)) from None
    return Result(
        T_target_source=np.array(r.T_target_source),
        converged=bool(r.converged),
        iterations=int(r.iterations),
        num_inliers=int(r.num_inliers),
        fitness=float(r.fitness),
        information=np.array(r.information),
    )
