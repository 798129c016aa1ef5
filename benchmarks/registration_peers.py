"""How benchmarks/registration.py installs and calls each library: legofn, small_gicp and
Open3D (pip), PCL's NDT and GICP (apt libpcl-dev plus benchmarks/pcl). Every runner takes raw
source and target points and an initial guess and returns T_target_source, under the same
settings (below) for every library."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PCL_BUILD = ROOT / "build" / "bench-pcl"
VOXEL_M, MAX_CORR_M, MAX_IT, NEIGHBORS, EPS = 0.25, 1.0, 64, 20, 1e-4
NDT_RESOLUTION_M = 1.0


def ensure_python_peers() -> None:
    missing = []
    for module, package in (("small_gicp", "small_gicp"), ("open3d", "open3d")):
        try:
            __import__(module)
        except ImportError:
            missing.append(package)
    if not missing:
        return
    # Every installed package is held at its version: the peers' own dependencies must not
    # move the venv's (open3d's pulled psutil past ouster-sdk's psutil<6).
    pip = [sys.executable, "-m", "pip"]
    freeze = subprocess.run([*pip, "freeze", "--exclude-editable"], capture_output=True, text=True)
    pins = [line for line in freeze.stdout.splitlines() if "==" in line]
    with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as f:
        f.write("\n".join(pins) + "\n")
    print(f"installing {' '.join(missing)} with pip (installed packages held)", file=sys.stderr)
    try:
        subprocess.run([*pip, "install", "-q", "-c", f.name, *missing], check=True)
    finally:
        os.unlink(f.name)
    check = subprocess.run([*pip, "check"], capture_output=True, text=True)
    if check.returncode != 0:
        sys.exit(f"pip check failed after installing {' '.join(missing)}:\n{check.stdout}")


def ensure_pcl_bench() -> Path | None:
    exe = PCL_BUILD / "pcl_bench"
    if exe.exists():
        return exe
    if not Path("/usr/include/pcl-1.13").exists() and not list(Path("/usr/include").glob("pcl-*")):
        sudo = [] if os.geteuid() == 0 else ["sudo"]
        print("installing libpcl-dev with apt", file=sys.stderr)
        env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
        apt = [*sudo, "apt-get", "install", "-y", "-qq", "--no-install-recommends", "libpcl-dev"]
        if subprocess.run(apt, env=env).returncode != 0:
            print("PCL unavailable: apt-get install libpcl-dev failed", file=sys.stderr)
            return None
    src = ROOT / "benchmarks" / "pcl"
    subprocess.run(["cmake", "-S", src, "-B", PCL_BUILD, "-DCMAKE_BUILD_TYPE=Release"], check=True)
    subprocess.run(["cmake", "--build", PCL_BUILD, "-j", "2"], check=True)
    return exe


Runner = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def legofn_runner(method: str, threads: int, **extra) -> Runner:
    from legofn.registration import align

    def run(src: np.ndarray, tgt: np.ndarray, init: np.ndarray) -> np.ndarray:
        return align(
            src, tgt, method=method, init=init, num_threads=threads,
            downsampling_resolution=VOXEL_M, max_correspondence_distance=MAX_CORR_M,
            max_iterations=MAX_IT, num_neighbors=NEIGHBORS, translation_eps_m=EPS,
            rotation_eps_rad=EPS, resolution_m=NDT_RESOLUTION_M, **extra,
        ).T_target_source  # fmt: skip

    return run


def small_gicp_runner(kind: str, threads: int) -> Runner:
    import small_gicp

    def run(src: np.ndarray, tgt: np.ndarray, init: np.ndarray) -> np.ndarray:
        s, _ = small_gicp.preprocess_points(src, VOXEL_M, NEIGHBORS, threads)
        t, tree = small_gicp.preprocess_points(tgt, VOXEL_M, NEIGHBORS, threads)
        common = dict(
            max_correspondence_distance=MAX_CORR_M, num_threads=threads,
            max_iterations=MAX_IT, rotation_epsilon=EPS, translation_epsilon=EPS,
        )  # fmt: skip
        if kind == "VGICP":
            voxels = small_gicp.GaussianVoxelMap(NDT_RESOLUTION_M)
            voxels.insert(t)
            return small_gicp.align(voxels, s, init, **common).T_target_source
        return small_gicp.align(t, s, tree, init, registration_type=kind, **common).T_target_source

    return run


def open3d_runner(kind: str) -> Runner:
    import open3d as o3d

    reg = o3d.pipelines.registration

    def cloud(points: np.ndarray):
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
        return pc.voxel_down_sample(VOXEL_M)

    def run(src: np.ndarray, tgt: np.ndarray, init: np.ndarray) -> np.ndarray:
        s, t = cloud(src), cloud(tgt)
        knn = o3d.geometry.KDTreeSearchParamKNN(NEIGHBORS)
        criteria = reg.ICPConvergenceCriteria(1e-6, 1e-6, MAX_IT)
        if kind == "GICP":
            s.estimate_covariances(knn)
            t.estimate_covariances(knn)
            estimation = reg.TransformationEstimationForGeneralizedICP()
            r = reg.registration_generalized_icp(s, t, MAX_CORR_M, init, estimation, criteria)
        else:
            t.estimate_normals(knn)
            estimation = reg.TransformationEstimationPointToPlane()
            r = reg.registration_icp(s, t, MAX_CORR_M, init, estimation, criteria)
        return np.asarray(r.transformation)

    return run


def pcl_runner(exe: Path, kind: str, workdir: Path) -> Callable[..., tuple[np.ndarray, float]]:
    def run(src: np.ndarray, tgt: np.ndarray, init: np.ndarray) -> tuple[np.ndarray, float]:
        paths = [workdir / "source.f32", workdir / "target.f32", workdir / "init.txt"]
        src.astype(np.float32).tofile(paths[0])
        tgt.astype(np.float32).tofile(paths[1])
        np.savetxt(paths[2], init)
        args = [str(exe), kind, *map(str, paths), str(VOXEL_M), str(NDT_RESOLUTION_M)]
        out = subprocess.run([*args, str(MAX_CORR_M)], capture_output=True, text=True, check=True)
        values = out.stdout.split()
        return np.array(values[2:], dtype=float).reshape(4, 4), float(values[0]) / 1000.0

    return run
