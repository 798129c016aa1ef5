"""Continuous sensor trajectories: driving on the ground, or read from KITTI / TUM / GNSS files."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy import signal

from legofn.errors import InputError
from legofn.sim.geometry import (
    interpolate_poses,
    make_poses,
    matrix_to_quat,
    quat_to_matrix,
    rpy_to_matrix,
)
from legofn.sim.ground import Ground

# KITTI's camera frame (x right, y down, z forward) -> LiDAR-like frame (x forward, y left,
# z up): columns are the LiDAR axes expressed in camera coordinates.
R_CAM_LIDAR = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


@dataclasses.dataclass
class Trajectory:
    """Sensor poses T_world_lidar sampled densely in time; poses in between are interpolated."""

    times_s: np.ndarray  # (n,) increasing
    positions: np.ndarray  # (n, 3)
    quats: np.ndarray  # (n, 4) x y z w

    def pose(self, t_s) -> tuple[np.ndarray, np.ndarray]:
        """Rotations (..., 3, 3) and positions (..., 3) at times t_s."""
        return interpolate_poses(self.times_s, self.quats, self.positions, np.asarray(t_s, float))

    def matrix(self, t_s) -> np.ndarray:
        return make_poses(*self.pose(t_s))

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1] - self.times_s[0])

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.positions, axis=0), axis=1).sum())


def drive_on_ground(
    times_s: np.ndarray,
    xy: np.ndarray,
    yaw_rad: np.ndarray,
    ground: Ground,
    mount_height_m: float,
    relief: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    wheelbase_m: float = 1.0,
    track_m: float = 0.8,
) -> Trajectory:
    """A vehicle following (xy, yaw) on the ground: height and roll/pitch follow the terrain
    under its wheels. `relief(x, y)` is the soil's cm-scale relief that the wheels also ride
    (true motion: the platform shakes as it drives over it, and not while it stands)."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    fwd, left = np.stack([c, s], 1), np.stack([-s, c], 1)
    # Four wheels at the corners: front-left, front-right, rear-left, rear-right.
    at = [
        (a * 0.5 * wheelbase_m) * fwd + (b * 0.5 * track_m) * left for a in (1, -1) for b in (1, -1)
    ]
    h = [ground.height(*(xy + w).T) for w in at]
    if relief is not None:
        dt = float(np.median(np.diff(times_s)))
        h = [
            hw + _body_filter(_tyre_patch(relief, xy + w, fwd, left), dt)
            for hw, w in zip(h, at, strict=True)
        ]
    fl, fr, rl, rr = h
    pitch = -np.arctan2(0.5 * (fl + fr - rl - rr), wheelbase_m)
    roll = np.arctan2(0.5 * (fl + rl - fr - rr), track_m)
    z = 0.25 * (fl + fr + rl + rr) + mount_height_m
    r = rpy_to_matrix(roll, pitch, yaw_rad)
    return Trajectory(np.asarray(times_s, float), np.column_stack([xy, z]), matrix_to_quat(r))


TYRE_PATCH_M = (0.2, 0.2)  # a field robot's tyre (0.3-0.4 m across): footprint and envelope
BODY_HZ, BODY_DAMPING = 4.0, 0.4  # the body's bounce on its tyres


def _tyre_patch(relief, xy: np.ndarray, fwd: np.ndarray, left: np.ndarray) -> np.ndarray:
    """The relief a tyre stands on: its mean over the footprint (a tyre bridges bumps shorter
    than its patch, so the shortest waves of the relief barely move the wheel)."""
    u = np.linspace(-0.5, 0.5, 3)
    h = [
        relief(*(xy + a * TYRE_PATCH_M[0] * fwd + b * TYRE_PATCH_M[1] * left).T)
        for a in u
        for b in u
    ]
    return np.mean(h, axis=0)


def _body_filter(h: np.ndarray, dt_s: float) -> np.ndarray:
    """The wheel's relief seen through the body's bounce on its tyres (a damped second-order
    low-pass at BODY_HZ): at walking speed the relief's 0.1-1 m waves arrive at 1-10 Hz."""
    wn = 2 * np.pi * BODY_HZ
    b, a = signal.bilinear([wn**2], [1.0, 2 * BODY_DAMPING * wn, wn**2], fs=1.0 / dt_s)
    out, _ = signal.lfilter(b, a, h, zi=signal.lfilter_zi(b, a) * h[0])
    return out


def _numbers(path: Path) -> np.ndarray:
    try:
        rows = [
            ln.split()
            for ln in path.read_text().splitlines()
            if ln.strip() and not ln.lstrip().startswith("#")
        ]
        width = {len(r) for r in rows}
        if len(width) != 1 or not rows:
            raise ValueError("rows of different lengths" if rows else "no rows")
        return np.array(rows, dtype=float)
    except (OSError, ValueError) as e:
        raise InputError(path, f"cannot read trajectory ({e})") from None


def _hhmmss_to_s(v: np.ndarray) -> np.ndarray:
    hh = np.floor(v / 10000)
    mm = np.floor((v - hh * 10000) / 100)
    return hh * 3600 + mm * 60 + (v - hh * 10000 - mm * 100)


@dataclasses.dataclass
class TrackFile:
    """A trajectory read from a file: either full poses or ground-vehicle positions only."""

    times_s: np.ndarray
    positions: np.ndarray  # (n, 3), first sample at the origin
    quats: np.ndarray | None  # None: positions only (GNSS); headings come from the motion
    format: str


def read_track(path: str | Path, frame: str = "auto") -> TrackFile:
    """KITTI (12 numbers per line; 10 Hz assumed), TUM (t x y z qx qy qz qw) or the MTLS RTK
    GNSS log (6 columns: hhmmss.ss, ?, easting, northing, height, ?; 5 Hz).

    KITTI ground truth is in the camera frame (x right, y down, z forward); with frame="auto"
    a KITTI file whose positions vary least along y (the camera's vertical) is converted to a
    LiDAR-like frame by T_lidar0_lidar = C^T T_cam0_cam C with C = R_CAM_LIDAR; the offset
    between KITTI's camera and Velodyne is ignored. frame="camera" forces, "lidar" skips it.
    """
    path = Path(path)
    a = _numbers(path)
    if a.shape[1] == 12:
        t = make_poses(a[:, [0, 1, 2, 4, 5, 6, 8, 9, 10]].reshape(-1, 3, 3), a[:, [3, 7, 11]])
        spread = np.ptp(t[:, :3, 3], axis=0)
        camera = frame == "camera" or (frame == "auto" and spread[1] < min(spread[0], spread[2]))
        if camera:
            c = make_poses(R_CAM_LIDAR, np.zeros(3))
            t = np.linalg.inv(c) @ t @ c
        t = np.linalg.inv(t[0]) @ t
        return TrackFile(
            0.1 * np.arange(len(a)), t[:, :3, 3], matrix_to_quat(t[:, :3, :3]), "kitti"
        )
    if a.shape[1] == 8:
        r = quat_to_matrix(a[:, 4:8])
        t = make_poses(r, a[:, 1:4])
        t = np.linalg.inv(t[0]) @ t
        return TrackFile(a[:, 0] - a[0, 0], t[:, :3, 3], matrix_to_quat(t[:, :3, :3]), "tum")
    if a.shape[1] == 6 and a[:, 0].max() < 240000:
        t = _hhmmss_to_s(a[:, 0])
        keep = np.concatenate([[True], np.diff(t) > 0])
        p = a[keep][:, 2:5]
        return TrackFile(t[keep] - t[0], p - p[0], None, "mtls-gnss")
    raise InputError(
        path,
        f"unknown trajectory format ({a.shape[1]} numbers per line; KITTI 12, TUM 8, MTLS GNSS 6)",
    )


def headings_from_motion(
    times_s: np.ndarray, xy: np.ndarray, smooth_s: float = 2.0, min_speed_mps: float = 0.1
):
    """Smoothed positions and headings of a ground vehicle from positions only: heading follows
    the direction of travel and holds while the vehicle stands."""
    dt = np.median(np.diff(times_s))
    k = max(int(smooth_s / dt), 1) | 1
    w = np.ones(k) / k
    pad = np.concatenate([np.repeat(xy[:1], k // 2, 0), xy, np.repeat(xy[-1:], k // 2, 0)])
    sm = np.stack([np.convolve(pad[:, i], w, mode="valid") for i in range(2)], 1)
    v = np.gradient(sm, times_s, axis=0)
    speed = np.linalg.norm(v, axis=1)
    yaw = np.arctan2(v[:, 1], v[:, 0])
    moving = np.flatnonzero(speed > min_speed_mps)
    if len(moving) == 0:
        return sm, np.zeros(len(xy))
    # Hold the last heading through stops (and the first one before the first motion).
    idx = np.maximum.accumulate(np.where(speed > min_speed_mps, np.arange(len(xy)), -1))
    idx = np.where(idx < 0, moving[0], idx)
    return sm, np.unwrap(yaw[idx])


def write_tum(path: str | Path, times_s: np.ndarray, poses: np.ndarray) -> None:
    q = matrix_to_quat(poses[:, :3, :3])
    rows = np.column_stack([times_s, poses[:, :3, 3], q])
    np.savetxt(path, rows, fmt="%.9f", delimiter=" ")


def gnss_to_tum(src: str | Path, dst: str | Path) -> None:
    """Converts the MTLS RTK GNSS log to TUM (heading from the direction of travel)."""
    tr = read_track(src)
    if tr.quats is not None:
        raise InputError(src, "not a positions-only GNSS log")
    xy, yaw = headings_from_motion(tr.times_s, tr.positions[:, :2])
    poses = make_poses(
        rpy_to_matrix(0 * yaw, 0 * yaw, yaw), np.column_stack([xy, tr.positions[:, 2]])
    )
    write_tum(dst, tr.times_s, poses)
