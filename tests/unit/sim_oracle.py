"""Oracles for the simulator's C++ ray caster and floor: the same sweep cast by plain numpy,
and the floor's relief, grass and echoes (the numpy model that realism.py had, moved here).

Culling: each primitive's horizontal circle and z extent give an azimuth span and an elevation
span as seen from the sensor; only the rays of the range-image window inside both spans are
tested (padded by the sensor's tilt, its yaw change and its travel during the sweep). The ray
casting is exact for each candidate pair; the nearest hit per ray wins. The ground crossing is
bracketed, marched, refined by false position and polished by Newton, as in C++.
"""

from __future__ import annotations

import numpy as np
from legofn.sim.raycast import Hits, SensorRays
from legofn.sim.scene import BOX, CYLINDER, ELLIPSOID, GROUND, Prims

# Samples per ray over the range bracket where it can meet the ground.
_MARCH_SAMPLES = 10


def _ground_f(ground, o: np.ndarray, d: np.ndarray, r: np.ndarray) -> np.ndarray:
    p = o + r[:, None] * d
    return p[:, 2] - ground.height(p[:, 0], p[:, 1])


def _ground_newton(ground, o: np.ndarray, d: np.ndarray, r: np.ndarray, steps: int) -> np.ndarray:
    for _ in range(steps):
        p = o + r[:, None] * d
        gx, gy = ground.gradient(p[:, 0], p[:, 1])
        df = d[:, 2] - gx * d[:, 0] - gy * d[:, 1]
        step = (p[:, 2] - ground.height(p[:, 0], p[:, 1])) / np.where(np.abs(df) > 1e-6, df, -1e-6)
        r = r - np.clip(step, -0.5, 0.5)
    return r


def ground_intersect(
    ground, origins: np.ndarray, dirs: np.ndarray, max_range_m: float
) -> np.ndarray:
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
        ground.max_height_m + 1e-3,
        ground.min_height_m - 1e-3,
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
    f = pts[..., 2] - ground.height(pts[..., 0], pts[..., 1])
    below = f < 0
    hit = below.any(1) & (f[:, 0] >= 0)
    k = np.argmax(below, 1)[hit]
    o, d, r, f = o[hit], d[hit], r[hit], f[hit]
    rows = np.arange(len(k))
    a, fa = r[rows, k - 1], f[rows, k - 1]
    b, fb = r[rows, k], f[rows, k]
    for _ in range(6):
        c = b - fb * (b - a) / np.where(fb != fa, fb - fa, 1e-12)
        fc = _ground_f(ground, o, d, c)
        left = fc * fb < 0  # root between c and b: c replaces a
        a = np.where(left, b, a)
        fa = np.where(left, fb, fa * 0.5)  # Illinois: halve the stale end
        b, fb = c, fc
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    t[cand[hit]] = np.clip(_ground_newton(ground, o, d, b, 2), lo, hi)
    return t


def _intersect(p: Prims, idx: np.ndarray, o: np.ndarray, d: np.ndarray, rng, porous: bool):
    """Entry range (inf for a miss) and surface normal of rays o + t d with primitives idx."""
    c, s, yaw = p.center[idx], p.size[idx], p.yaw_rad[idx]
    inf = np.full(len(idx), np.inf)
    if p.kind == CYLINDER:
        ox, oy = o[:, 0] - c[:, 0], o[:, 1] - c[:, 1]
        a = d[:, 0] ** 2 + d[:, 1] ** 2
        b = ox * d[:, 0] + oy * d[:, 1]
        cc = ox * ox + oy * oy - s[:, 0] ** 2
        disc = b * b - a * cc
        ok = (disc > 0) & (a > 1e-12) & (cc > 0)
        t = np.where(ok, (-b - np.sqrt(np.where(ok, disc, 0))) / np.where(a > 1e-12, a, 1), np.inf)
        z = o[:, 2] + t * d[:, 2]
        t = np.where((t > 0) & (z >= c[:, 2]) & (z <= c[:, 2] + s[:, 2]), t, np.inf)
        n = np.stack([ox + t * d[:, 0], oy + t * d[:, 1], np.zeros(len(t))], 1)
        return t, n
    cy, sy = np.cos(yaw), np.sin(yaw)
    rel = o - c
    lo = np.stack([cy * rel[:, 0] + sy * rel[:, 1], -sy * rel[:, 0] + cy * rel[:, 1], rel[:, 2]], 1)
    ld = np.stack([cy * d[:, 0] + sy * d[:, 1], -sy * d[:, 0] + cy * d[:, 1], d[:, 2]], 1)
    if p.kind == BOX:
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / np.where(np.abs(ld) > 1e-12, ld, 1e-12)
            t1, t2 = (-s - lo) * inv, (s - lo) * inv
        tn, tf = np.minimum(t1, t2), np.maximum(t1, t2)
        axis = np.argmax(tn, 1)
        tmin, tmax = tn.max(1), tf.min(1)
        t = np.where((tmin > 0) & (tmax >= tmin), tmin, inf)
        nl = np.zeros_like(lo)
        rows = np.arange(len(t))
        nl[rows, axis] = -np.sign(ld[rows, axis])
        n = np.stack([cy * nl[:, 0] - sy * nl[:, 1], sy * nl[:, 0] + cy * nl[:, 1], nl[:, 2]], 1)
        return t, n
    assert p.kind == ELLIPSOID
    uo, ud = lo / s, ld / s
    a = np.sum(ud * ud, 1)
    b = np.sum(uo * ud, 1)
    cc = np.sum(uo * uo, 1) - 1
    disc = b * b - a * cc
    ok = disc > 0
    sq = np.sqrt(np.where(ok, disc, 0))
    t_in, t_out = (-b - sq) / a, (-b + sq) / a
    t = np.where(ok & (t_in > 0), t_in, np.inf)
    g = (uo + np.where(np.isfinite(t), t, 0)[:, None] * ud) / s
    n = np.stack([cy * g[:, 0] - sy * g[:, 1], sy * g[:, 0] + cy * g[:, 1], g[:, 2]], 1)
    dens = p.density_per_m[idx]
    if porous and np.any(dens > 0):
        # Beer-Lambert foliage: the free path inside the crown is exponential with mean
        # 1/density; beams that leave the crown before meeting a leaf pass through.
        depth = rng.exponential(1.0, len(idx)) / np.maximum(dens, 1e-6)
        tp = np.maximum(t_in, 0) + depth
        tp = np.where(ok & (t_out > 0) & (tp < t_out), tp, np.inf)
        leaf = rng.normal(size=(len(idx), 3))  # a leaf's orientation is random
        leaf *= -np.sign(np.sum(leaf * d, 1))[:, None]
        vol = dens > 0
        t = np.where(vol, tp, t)
        n = np.where(vol[:, None], leaf, n)
    return t, n


def _candidates(
    p: Prims, sensor: SensorRays, origin: np.ndarray, yaw: float, pad
) -> tuple[np.ndarray, np.ndarray]:
    """(primitive index, flat ray index) pairs whose range-image windows may contain a hit."""
    tilt_rad, yaw_pad_rad, travel_m = pad
    rows, cols = sensor.shape
    cxy, r_xy, z_lo, z_hi = p.bounds()
    v = cxy - origin[:2]
    dist = np.hypot(v[:, 0], v[:, 1])
    r_pad = r_xy + travel_m + 0.05
    keep = dist - r_pad < sensor.max_range_m
    near = dist <= r_pad + 1e-3
    az = np.arctan2(v[:, 1], v[:, 0]) - yaw
    half = np.where(near, np.pi, np.arcsin(np.clip(r_pad / np.maximum(dist, 1e-9), 0, 1)))
    half = half + yaw_pad_rad + tilt_rad * (1 + np.tan(np.abs(sensor.elevation_rad).max()))
    d_near = np.maximum(dist - r_pad, 0.05)
    d_far = dist + r_pad
    zl, zh = z_lo - origin[2] - travel_m, z_hi - origin[2] + travel_m
    el_lo = np.arctan2(zl, np.where(zl < 0, d_near, d_far)) - tilt_rad
    el_hi = np.arctan2(zh, np.where(zh > 0, d_near, d_far)) + tilt_rad
    r0 = np.searchsorted(sensor.elevation_rad, el_lo)
    r1 = np.searchsorted(sensor.elevation_rad, el_hi, side="right")
    full = half >= np.pi
    step = 2 * np.pi / cols
    c0 = np.floor((np.pi - (az + half)) / step - 0.5).astype(np.int64)
    nc = np.where(full, cols, np.minimum(np.ceil(2 * half / step).astype(np.int64) + 2, cols))
    c0 = np.where(full, 0, c0)
    nr = np.maximum(r1 - r0, 0)
    count = np.where(keep, nc * nr, 0)
    prim = np.repeat(np.arange(len(p)), count)
    if len(prim) == 0:
        return prim, prim, d_near
    start = np.cumsum(count) - count
    k = np.arange(len(prim)) - start[prim]
    nr_p = nr[prim]
    col = (c0[prim] + k // nr_p) % cols
    row = r0[prim] + k % nr_p
    return prim, row * cols + col, np.maximum(dist - r_pad, 0.0)


# Primitives are cast nearest first; a farther band skips rays already stopped in front of it.
_BANDS_M = (0.0, 5.0, 12.0, 30.0, np.inf)


def cast_numpy(prims, ground, sensor, origins, rotations, rng, porous=True) -> Hits:
    """The sweep cast by plain numpy: every candidate (primitive, ray) pair is intersected
    exactly, nearest first; leaf depths are drawn from rng (not the C++ caster's hash)."""
    rows, cols = sensor.shape
    dirs = np.einsum("cij,rcj->rci", rotations, sensor.dirs).reshape(-1, 3)
    orig = np.broadcast_to(origins[None], (rows, cols, 3)).reshape(-1, 3)
    n_rays = rows * cols
    rng_m = ground_intersect(ground, orig, dirs, sensor.max_range_m)
    label = np.full(n_rays, GROUND, dtype=np.uint32)
    refl = np.full(n_rays, 0.25)
    foliage = np.zeros(n_rays, dtype=bool)
    gh = np.isfinite(rng_m)
    normal = np.zeros((n_rays, 3))
    normal[:, 2] = 1.0
    if gh.any():
        hp = orig[gh] + rng_m[gh, None] * dirs[gh]
        normal[gh] = ground.normal(hp[:, 0], hp[:, 1])
    mid = cols // 2
    fwd = rotations[mid][:, 0]
    yaw = float(np.arctan2(fwd[1], fwd[0]))
    tilt = float(np.arccos(np.clip(rotations[:, 2, 2].min(), -1, 1)))
    yaw_change = float(
        np.abs(
            np.angle(rotations[-1, 0, 0] + 1j * rotations[-1, 1, 0])
            - np.angle(rotations[0, 0, 0] + 1j * rotations[0, 1, 0])
        )
        % (2 * np.pi)
    )
    yaw_change = min(yaw_change, 2 * np.pi - yaw_change)
    travel = float(np.linalg.norm(origins[-1] - origins[0]))
    pad = (tilt + 0.01, yaw_change + 0.01, travel)
    cands = [_candidates(p, sensor, origins[mid], yaw, pad) if len(p) else None for p in prims]
    for lo, hi in zip(_BANDS_M[:-1], _BANDS_M[1:], strict=True):
        for p, cand in zip(prims, cands, strict=True):
            if cand is None or len(cand[0]) == 0:
                continue
            pi, ri, d_near = cand
            dn = d_near[pi]
            sel = np.flatnonzero((dn >= lo) & (dn < hi))
            sel = sel[dn[sel] < rng_m[ri[sel]]]
            if len(sel) == 0:
                continue
            pi_s, ri_s = pi[sel], ri[sel]
            t, n = _intersect(p, pi_s, orig[ri_s], dirs[ri_s], rng, porous and p.kind == ELLIPSOID)
            hit = (t < rng_m[ri_s]) & (t >= sensor.min_range_m * 0.5)
            pi_s, ri_s, t, n = pi_s[hit], ri_s[hit], t[hit], n[hit]
            if len(ri_s) == 0:
                continue
            best = rng_m.copy()
            np.minimum.at(best, ri_s, t)
            win = t == best[ri_s]
            pi_s, ri_s, t, n = pi_s[win], ri_s[win], t[win], n[win]
            rng_m[ri_s] = t
            label[ri_s] = p.label[pi_s]
            refl[ri_s] = p.reflectivity[pi_s]
            vol = porous and p.kind == ELLIPSOID
            foliage[ri_s] = (p.density_per_m[pi_s] > 0) if vol else False
            normal[ri_s] = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    cos_inc = np.abs(np.sum(normal * dirs, 1))
    return Hits(
        rng_m.reshape(rows, cols),
        label.reshape(rows, cols),
        refl.reshape(rows, cols),
        cos_inc.reshape(rows, cols),
        foliage.reshape(rows, cols),
    )


def cell_uniform_numpy(p: np.ndarray, cell_m: float, seed: int) -> np.ndarray:
    """A uniform number in [0, 1) per world cell of cell_m: splitmix64 of the cell index of
    the points p (n, 2 or 3)."""
    idx = np.floor(np.asarray(p) / cell_m).astype(np.int64).view(np.uint64)
    z = np.full(len(idx), np.uint64(seed % 2**63))
    with np.errstate(over="ignore"):
        for k, m in enumerate((0x9E3779B97F4A7C15, 0xC2B2AE3D27D4EB4F, 0x165667B19E3779F9)):
            if k < idx.shape[1]:
                z ^= idx[:, k] * np.uint64(m)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z ^= z >> np.uint64(31)
    return (z >> np.uint64(11)).astype(np.float64) * 2.0**-53


def floor_height_numpy(r, x: np.ndarray, y: np.ndarray, seed: int) -> np.ndarray:
    """Height of the floor above the smooth ground at world (x, y): relief plus grass."""
    out = np.zeros(np.shape(x))
    if r.floor_relief_m > 0:
        k = 16
        w = np.random.default_rng([seed, 11])
        wl, ang, ph = w.uniform(0.1, 1.0, k), w.uniform(0, np.pi, k), w.uniform(0, 2 * np.pi, k)
        for lam, a, p in zip(wl, ang, ph, strict=True):
            out += np.sin(2 * np.pi * (np.cos(a) * x + np.sin(a) * y) / lam + p)
        out *= r.floor_relief_m * np.sqrt(2.0 / k)
    if r.grass_height_m > 0 and r.grass_cover > 0:
        xy = np.column_stack([x, y])
        clump = cell_uniform_numpy(xy, 0.1, seed) < r.grass_cover
        top = r.grass_height_m * (0.3 + cell_uniform_numpy(xy, 0.03, seed + 1))  # blades
        out += np.where(clump, top, 0.0)
    return out


def floor_echo_numpy(h: Hits, r, rng_m: np.ndarray, cos: np.ndarray, seed: int) -> np.ndarray:
    """Ranges of floor beams stopped by the relief and the grass clumps before the smooth
    ground: the first of 24 samples along the beam's last stretch (from the sensor) where the
    floor stands as high as the beam, else the soil's relief under the beam."""
    out = rng_m.copy()
    g = (h.label == GROUND) & np.isfinite(rng_m)
    p, d, c = h.point_world[g], h.dir_world[g], cos[g]
    top = max(r.grass_height_m * 1.3, 3 * r.floor_relief_m)
    path = np.minimum(top / c, 3.0)
    s = path[:, None] * np.linspace(1.0, 0.0, 24)[None]  # back from the soil
    q = p[:, None, :2] - s[..., None] * d[:, None, :2]
    floor = floor_height_numpy(r, q[..., 0].ravel(), q[..., 1].ravel(), seed).reshape(s.shape)
    blocked = floor >= s * c[:, None]  # the beam's height above the smooth ground there
    first = np.argmax(blocked, axis=1)
    hit = blocked[np.arange(len(first)), first]
    soil = floor[:, -1] / c  # no clump on the way: the relief under the beam
    out[g] -= np.where(hit, s[np.arange(len(first)), first], np.clip(soil, -1.0, 1.0))
    return out
