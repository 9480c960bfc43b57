"""Scene benchmark: height-map build, bilinear queries, signed distance (Coal vs trimesh).

Run: ``python benchmarks/scene.py`` (appends nothing; ``--write`` replaces the
"## Scene" section of benchmarks/RESULTS.md with this run's numbers).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import _report  # benchmarks/_report.py, beside this script
import numpy as np
import trimesh

from physdyn.scene import Scene

RESULTS = _report.RESULTS


def terrain(n: int = 224, size: float = 10.0, seed: int = 0) -> trimesh.Trimesh:
    """A noisy height-field terrain mesh: (n-1)^2 * 2 faces (99,458 for n = 224)."""
    rng = np.random.default_rng(seed)
    xs = np.linspace(-size / 2, size / 2, n)
    X, Z = np.meshgrid(xs, xs, indexing="ij")
    Y = 0.3 * np.sin(X) * np.cos(0.7 * Z) + 0.02 * rng.standard_normal(X.shape)
    v = np.stack([X.ravel(), Y.ravel(), Z.ravel()], 1)
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    f = np.concatenate(
        [np.stack([a, d, c], -1).reshape(-1, 3), np.stack([a, c, b], -1).reshape(-1, 3)]
    )
    return trimesh.Trimesh(v, f, process=False)


def best(fn, repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def machine() -> str:
    try:
        import embreex  # noqa: F401

        emb = "embreex installed"
    except ImportError:
        emb = "no embreex"
    return _report.machine(("numpy", "scipy", "trimesh", "coal")) + f"; {emb}"


def run(tmp: Path) -> list[str]:
    rng = np.random.default_rng(1)
    lines = []
    # 1. Height map of a ~100k-face mesh at 1024^2 (from a file, cache disabled).
    mesh = terrain()
    path = tmp / "terrain.ply"
    mesh.export(path)
    scene = Scene.from_mesh(path)
    t0 = time.perf_counter()
    hm = scene.heightmap(cache=False)
    t_build = time.perf_counter() - t0
    lines.append(
        f"| height map build, terrain {len(mesh.faces):,} faces, 1024 x 1024 (raster) "
        f"| {t_build:.2f} s | < 10 s |"
    )
    # 2. 10^6 bilinear queries, uniform over the grid (worst case for the cache).
    x0, z0, x1, z1 = hm.bounds
    x = rng.uniform(x0, x1, 10**6)
    z = rng.uniform(z0, z1, 10**6)
    t_h = best(lambda: scene.height(x, z))
    t_n = best(lambda: scene.normal(x, z))
    lines.append(f"| 10^6 bilinear height queries | {t_h * 1e3:.1f} ms | < 50 ms |")
    lines.append(f"| 10^6 normal queries | {t_n * 1e3:.1f} ms | - |")
    # 3. 10^4 signed distances: Coal BVH vs trimesh.proximity.signed_distance.
    sphere = trimesh.creation.icosphere(subdivisions=6, radius=1.0)
    spath = tmp / "sphere.stl"
    sphere.export(spath)
    ss = Scene.from_mesh(spath)
    pts = rng.uniform(-1.5, 1.5, (10**4, 3))
    t0 = time.perf_counter()
    d_coal = ss.signed_distance(pts)
    t_coal = time.perf_counter() - t0
    t0 = time.perf_counter()
    d_tm = trimesh.proximity.signed_distance(ss.mesh, pts)  # trimesh: positive INSIDE
    t_tm = time.perf_counter() - t0
    err = np.abs(d_coal + d_tm).max()
    exact = np.abs(d_coal - (1.0 - np.linalg.norm(pts, axis=1)) * -1).max()
    lines.append(
        f"| 10^4 signed distances, icosphere {len(sphere.faces):,} faces: Coal | "
        f"{t_coal * 1e3:.0f} ms | - |"
    )
    lines.append(
        f"| same points, trimesh.proximity.signed_distance | {t_tm * 1e3:.0f} ms | "
        f"ratio trimesh/Coal = {t_tm / t_coal:.1f}x; max abs difference {err:.1e} m; "
        f"max error vs the exact sphere {exact:.1e} m (facets) |"
    )
    # Stairs (primitive scene, 5 solids incl. the floor).
    st = Scene.stairs()
    t0 = time.perf_counter()
    st.heightmap()
    t_st = time.perf_counter() - t0
    sp = rng.uniform([-1.5, -0.2, -0.5], [1.5, 1.0, 2.7], (10**4, 3))
    t_sd = best(lambda: st.signed_distance(sp), 3)
    lines.append(f"| Scene.stairs() height map 1024 x 1024 (first query) | {t_st:.2f} s | - |")
    lines.append(f"| 10^4 signed distances on Scene.stairs() | {t_sd * 1e3:.0f} ms | - |")
    lines += refine_scene_queries()
    return lines


def refine_scene_queries(frames: int = 1500, repeat: int = 3) -> list[str]:
    """What the optimizer's per-frame scene query costs on stairs, before and after.

    Before: the numpy height-map query and the mesh check of every joint within
    15 cm of the surface; now: the compiled query, and the mesh check only where it
    can drop a row (below the height map's top or above a steep cell); and now
    without the foot points' wall check, and without the check of where the answer
    takes the foot points. Runs alternate, in one process; the fastest of each is
    kept.
    """
    from physdyn import _surface_kernel, refinement, scene_query
    from physdyn.bench import bench_motion

    motion, body, scene = bench_motion(frames)
    hm = scene._default_map
    pts = np.random.default_rng(2).uniform([-1.0, 0.0, 0.0], [1.0, 1.0, 5.0], (28, 3))
    x, z = pts[:, 0].copy(), pts[:, 2].copy()
    compiled = best(lambda: [hm.surface(x, z) for _ in range(1000)]) / 1000
    numpy_ = best(lambda: [hm._surface_numpy(x, z) for _ in range(1000)]) / 1000
    refinement.refine(motion.slice(0, 60), body=body, scene=scene, progress=False)  # JIT
    level, rise = scene_query._LEVEL_NORMAL, scene_query._WALL_RISE
    kernel = _surface_kernel.AVAILABLE
    sides = scene_query.SceneQuery.sides_entered
    times: dict[str, list[float]] = {"before": [], "now": [], "no walls": [], "no sides": []}
    joints = {}
    try:
        for _ in range(repeat):
            for run in times:
                scene_query._LEVEL_NORMAL = np.inf if run == "before" else level
                _surface_kernel.AVAILABLE = kernel and run != "before"
                scene_query._WALL_RISE = np.inf if run == "no walls" else rise
                scene_query.SceneQuery.sides_entered = (  # type: ignore[method-assign]
                    (lambda *_: None) if run == "no sides" else sides
                )
                t0 = time.perf_counter()
                res = refinement.refine(motion, body=body, scene=scene, progress=False)
                times[run].append(time.perf_counter() - t0)
                joints[run] = res.joints
    finally:
        scene_query._LEVEL_NORMAL, _surface_kernel.AVAILABLE = level, kernel
        scene_query._WALL_RISE = rise
        scene_query.SceneQuery.sides_entered = sides  # type: ignore[method-assign]
    before, after, walls_off, sides_off = (
        min(times[k]) for k in ("before", "now", "no walls", "no sides")
    )
    diff = np.abs(joints["now"] - joints["before"]).max()
    moved = np.abs(joints["now"] - joints["no walls"]).max()
    resolved = np.abs(joints["now"] - joints["no sides"]).max()
    return [
        f"| optimizer's per-frame height-map query (28 points, demo stairs): compiled "
        f"| {compiled * 1e6:.1f} µs | numpy {numpy_ * 1e6:.1f} µs: {numpy_ / compiled:.0f}x |",
        f"| `refine`, demo walk up 3 stairs, {frames} frames at 60 fps: now "
        f"| {after:.2f} s ({frames / after:,.0f} frames/s) | before (numpy query, mesh check "
        f"of every joint within 15 cm): {before:.2f} s ({frames / before:,.0f} frames/s); "
        f"{before / after:.2f}x, best of {repeat} alternating runs; joints within "
        f"{diff * 1e3:.1g} mm |",
        f"| the same, without the wall rows of foot points and foot joints beside a riser "
        f"(`SceneQuery._beside_wall`) | {walls_off:.2f} s | with them {after / walls_off:.2f}x "
        f"the time; joints moved by up to {moved * 1e3:.0f} mm |",
        f"| the same, without the second solve of a frame whose answer steps a foot point "
        f"into a solid's side (`SceneQuery.sides_entered`) | {sides_off:.2f} s | with it "
        f"{after / sides_off:.2f}x the time; joints moved by up to {resolved * 1e3:.0f} mm |",
    ]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--write", action="store_true", help="write the Scene section of RESULTS.md")
    args = ap.parse_args()
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        rows = run(Path(tmp))
    section = "\n".join(
        [
            "## Scene",
            "",
            f"Command: `python benchmarks/scene.py --write` ({time.strftime('%Y-%m-%d')})",
            "",
            f"Machine: {machine()}",
            "",
            "| what | time | target / notes |",
            "| --- | --- | --- |",
            *rows,
            "",
        ]
    )
    print(section)
    if args.write:
        _report.write_section("Scene", section.split("\n", 1)[1])
        print(f"wrote {RESULTS}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
