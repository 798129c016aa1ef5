"""Writes a simulated sequence as a KITTI-style folder with labels and extra ground truth."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from legofn.errors import InputError


def write_kitti(seq, out_dir: str | Path) -> Path:
    """velodyne/*.bin (float32 x y z intensity), point_times/*.bin (float32 s since sweep start),
    labels/*.label (uint32), poses.txt (KITTI 3x4 rows, first scan's sensor frame), times.txt,
    gnss.txt (TUM), revisits.csv, boxes.json, meta.json."""
    out = Path(out_dir)
    try:
        for sub in ("velodyne", "labels", "point_times"):
            (out / sub).mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(out, f"cannot create output folder ({e.strerror})") from None
    for k, (scan, lab, pt) in enumerate(zip(seq.scans, seq.labels, seq.point_times, strict=True)):
        np.ascontiguousarray(scan, dtype="<f4").tofile(out / "velodyne" / f"{k:06d}.bin")
        np.ascontiguousarray(lab, dtype="<u4").tofile(out / "labels" / f"{k:06d}.label")
        np.ascontiguousarray(pt, dtype="<f4").tofile(out / "point_times" / f"{k:06d}.bin")
    np.savetxt(out / "poses.txt", seq.poses[:, :3, :].reshape(-1, 12), fmt="%.9e")
    np.savetxt(out / "times.txt", seq.times, fmt="%.6f")
    np.savetxt(out / "gnss.txt", seq.gnss, fmt="%.6f")
    with open(out / "revisits.csv", "w") as f:
        f.write("i,j,distance_m\n")
        for i, j in seq.revisits:
            d = float(np.linalg.norm(seq.poses[i, :2, 3] - seq.poses[j, :2, 3]))
            f.write(f"{i},{j},{d:.3f}\n")
    (out / "boxes.json").write_text(
        json.dumps({"frame": "first scan's sensor frame", "scans": seq.boxes})
    )
    (out / "meta.json").write_text(json.dumps(seq.meta, indent=2, sort_keys=True))
    return out
