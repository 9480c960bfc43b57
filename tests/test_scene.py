"""Tests of physdyn.scene: height maps, normals, signed distance, mesh input, CLI."""

from __future__ import annotations

import itertools
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh

from physdyn.cli import main
from physdyn.errors import InputError
from physdyn.scene import HeightMap, Scene, plot_heightmap

RNG = np.random.default_rng(0)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PHYSDYN_CACHE", str(tmp_path / "cache"))


def box_sdf(p, lo, hi):
    """Exact signed distance to an axis-aligned box (reference)."""
    c = 0.5 * (np.asarray(lo) + hi)
    e = 0.5 * (np.asarray(hi) - lo)
    q = np.abs(p - c) - e
    return np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(axis=-1), 0)


# ------------------------------------------------------------------ flat floor
def test_flat_is_instant_and_analytic():
    t0 = time.perf_counter()
    for _ in range(100):
        s = Scene.flat(0.3)
    assert (time.perf_counter() - t0) / 100 < 2e-3
    x = RNG.uniform(-500, 500, (7, 5))
    h, out = s.height(x, -x, return_outside=True)
    assert h.shape == (7, 5) and np.all(h == 0.3) and not out.any()
    n = s.normal(x, x)
    assert n.shape == (7, 5, 3)
    np.testing.assert_allclose(n, np.broadcast_to([0, 1, 0], n.shape))
    p = np.array([[0, 1.3, 0], [5, 0.0, 2], [1, 0.3, 1]])
    np.testing.assert_allclose(s.signed_distance(p), [1.0, -0.3, 0.0])
    assert float(s.height(1.0, 2.0)) == 0.3  # scalars work


# --------------------------------------------------------- bilinear and grid
def test_bilinear_exact_on_plane_and_normal():
    hm = HeightMap((-1.0, -2.0, 3.0, 1.0), (41, 31), np.zeros((41, 31)))
    X, Z = np.meshgrid(hm.xs, hm.zs, indexing="ij")
    a, b, c = 0.2, 0.3, -0.15
    hm = HeightMap(hm.bounds, hm.resolution, a + b * X + c * Z)
    x = RNG.uniform(-1, 3, 5000)
    z = RNG.uniform(-2, 1, 5000)
    np.testing.assert_allclose(hm.height(x, z), a + b * x + c * z, atol=1e-12)
    n = hm.normal(x, z)
    ref = np.array([-b, 1, -c]) / np.linalg.norm([-b, 1, -c])
    np.testing.assert_allclose(n, np.broadcast_to(ref, n.shape), atol=1e-12)
    # Bilinear in a cell with a non-planar corner: hand-computed value.
    g = np.zeros((2, 2))
    g[1, 1] = 1.0
    q = HeightMap((0.0, 0.0, 1.0, 1.0), (2, 2), g)
    assert q.height(0.5, 0.5) == pytest.approx(0.25)
    assert q.height(0.25, 1.0) == pytest.approx(0.25)


def test_outside_grid_clamps_and_flags():
    g = np.arange(12.0).reshape(4, 3)  # x nodes 0..3, z nodes 0..2
    hm = HeightMap((0.0, 0.0, 3.0, 2.0), (4, 3), g)
    h, out = hm.height([-1.0, 5.0, 1.0, 1.0, 3.0], [1.0, 2.0, -3.0, 0.5, 2.0], return_outside=True)
    np.testing.assert_allclose(h, [g[0, 1], g[3, 2], g[1, 0], 3.5, g[3, 2]])
    np.testing.assert_array_equal(out, [True, True, True, False, False])
    # Constant edge extension: no slope along the clamped axis.
    n = hm.normal([-1.0], [1.0])
    assert n[0, 0] == 0.0 and n[0, 2] < 0


def test_heightmap_save_load_roundtrip(tmp_path):
    hm = Scene.stairs(resolution=64).heightmap()
    path = hm.save(tmp_path / "hm.npz")
    back = HeightMap.load(path)
    assert back.bounds == hm.bounds and back.resolution == hm.resolution and back.key == hm.key
    np.testing.assert_array_equal(back.grid, hm.grid)
    with pytest.raises(InputError, match="no such file"):
        HeightMap.load(tmp_path / "missing.npz")
    np.savez(tmp_path / "bad.npz", grid=np.zeros((3, 3)))
    with pytest.raises(InputError, match="bounds"):
        HeightMap.load(tmp_path / "bad.npz")


def test_heightmap_validation():
    with pytest.raises(InputError, match="resolution"):
        HeightMap((0, 0, 1, 1), (1, 3), np.zeros((1, 3)))
    with pytest.raises(InputError, match="grid"):
        HeightMap((0, 0, 1, 1), (2, 2), np.full((2, 2), np.nan))
    with pytest.raises(InputError, match="bounds"):
        HeightMap((0, 0, -1, 1), (2, 2), np.zeros((2, 2)))
    with pytest.raises(InputError, match="resolution"):
        Scene.stairs().heightmap(resolution=1)
    with pytest.raises(InputError, match="resolution"):
        Scene.stairs(resolution=1)


# ------------------------------------------------------------------ primitives
def test_stairs_step_heights_and_normals():
    s = Scene.stairs(step_height=0.17, step_depth=0.30, n_steps=4, width=2.0, resolution=512)
    z = np.array([-0.3, 0.15, 0.45, 0.75, 1.05, 1.6, 2.5])  # floor, 4 treads, landing, floor
    np.testing.assert_allclose(s.height(np.zeros(7), z), [0, 0.17, 0.34, 0.51, 0.68, 0.68, 0])
    np.testing.assert_allclose(s.height(np.full(7, 1.5), z), 0.0)  # beside the staircase
    n = s.normal(np.zeros(5), np.array([0.15, 0.45, 0.75, 1.05, 1.6]))
    np.testing.assert_allclose(n, np.broadcast_to([0, 1, 0], n.shape), atol=1e-12)
    # The riser jump is spread over one cell only.
    dz = s.heightmap().spacing[1]
    assert s.height(0.0, 0.3 - 1.01 * dz) == pytest.approx(0.17)
    assert s.height(0.0, 0.3 + 1.01 * dz) == pytest.approx(0.34)


def test_stairs_direction_and_origin():
    s = Scene.stairs(
        step_height=0.2,
        step_depth=0.25,
        n_steps=3,
        origin=(1.0, 0.1, 2.0),
        direction=(-1, 0, 0),
        landing=0.5,
        resolution=256,
    )
    u = np.array([0.125, 0.375, 0.625, 0.9])
    np.testing.assert_allclose(
        s.height(1.0 - u, np.full(4, 2.0)), 0.1 + np.array([0.2, 0.4, 0.6, 0.6])
    )
    assert s.height(1.5, 2.0) == pytest.approx(0.1)  # floor at the origin's height


def test_ramp_height_and_tilted_normal():
    ang = 15.0
    s = Scene.ramp(rise=0.4, angle=ang, width=2.0, landing=0.5, resolution=512)
    L = 0.4 / np.tan(np.radians(ang))
    z = np.linspace(0.05, L - 0.05, 9)
    np.testing.assert_allclose(s.height(np.zeros(9), z), z * np.tan(np.radians(ang)), atol=1e-9)
    n = s.normal(np.zeros(9), z)
    ref = [0.0, np.cos(np.radians(ang)), -np.sin(np.radians(ang))]
    np.testing.assert_allclose(n, np.broadcast_to(ref, n.shape), atol=1e-9)
    assert s.height(0.0, L + 0.25) == pytest.approx(0.4)
    # Along +x the normal tilts towards -x.
    r = Scene.ramp(rise=0.5, length=2.0, direction=(1, 0, 0), resolution=256)
    np.testing.assert_allclose(
        r.normal(1.0, 0.0), np.array([-0.25, 1, 0]) / np.linalg.norm([-0.25, 1, 0]), atol=1e-9
    )


def test_box_on_floor_and_room_composition():
    floor = Scene.flat(0.0)
    stool = Scene.box((0.0, 0.0, 0.0), (0.4, 0.25, 0.3))
    table = Scene.box((1.0, 0.72, -0.5), (2.0, 0.75, 0.5))  # a table top (legs omitted)
    carpet = Scene.box((-2.0, 0.0, -1.0), (-0.5, 0.01, 1.0))
    room = Scene.compose(floor, stool, table, carpet, resolution=512)
    x = np.array([0.2, 1.5, -1.0, 3.0, -0.2])
    z = np.array([0.15, 0.0, 0.0, 0.0, 2.0])
    np.testing.assert_allclose(room.height(x, z), [0.25, 0.75, 0.01, 0.0, 0.0])
    np.testing.assert_allclose(room.normal(x, z), np.broadcast_to([0, 1, 0], (5, 3)), atol=1e-12)
    # Under the table the height map sees the table top, the signed distance the floor.
    p = np.array([[1.5, 0.3, 0.0], [1.5, 0.8, 0.0], [0.2, 0.2, 0.15], [0.2, 0.5, 0.15]])
    np.testing.assert_allclose(room.signed_distance(p), [0.3, 0.05, -0.05, 0.25], atol=1e-9)
    # A box alone (no floor): nodes without hit take the lowest vertex (its bottom), the
    # ground it stands on, not its top (which had raised the room around it).
    alone = Scene.box((0, 0, 0), (1, 0.5, 1), resolution=64)
    np.testing.assert_allclose(alone.height([0.5, 1.3, -0.3], [0.5, 0.5, 1.2]), [0.5, 0.0, 0.0])
    np.testing.assert_allclose(alone.clearance(np.array([[1.3, 0.0, 0.5]])), [0.0])
    legs = [Scene.box((x, 0, z), (x + 0.05, 0.72, z + 0.05)) for x in (1, 1.95) for z in (0, 0.95)]
    top = Scene.box((1.0, 0.72, 0.0), (2.0, 0.75, 1.0))
    table = Scene.compose(top, *legs, resolution=128)  # a table mesh with no floor
    np.testing.assert_allclose(table.height([1.5, 0.8], [0.5, 0.5]), [0.75, 0.0])


def test_overhangs_and_what_a_point_stands_on():
    """Undersides above the ground make overhangs; under one, the clearance and the
    nearest surface are the floor's, not the top's."""
    floor = Scene.flat(0.0)
    stool = Scene.box((0.0, 0.0, 0.0), (0.4, 0.45, 0.4))
    table = Scene.box((1.0, 0.72, -0.5), (2.0, 0.75, 0.5))  # a top above the floor
    for scene in (floor, Scene.stairs(), Scene.ramp(), Scene.compose(floor, stool), stool):
        assert not scene.has_overhangs, scene.name
    square = np.array([[0, 0.1, 0], [1, 0.1, 0], [1, 0.1, 1], [0, 0.1, 1]], dtype=float)
    assert not Scene.from_triangles(square, np.array([[0, 2, 1], [0, 3, 2]])).has_overhangs
    room = Scene.compose(floor, stool, table, resolution=512)
    assert room.has_overhangs
    p = np.array(
        [
            [1.5, 0.05, 0.0],  # under the table, 5 cm above the floor
            [1.5, -0.05, 0.0],  # under the table, 5 cm into the floor
            [1.5, 0.76, 0.0],  # 1 cm above the table top
            [1.5, 0.74, 0.0],  # 1 cm into the table top
            [0.2, 0.40, 0.2],  # 5 cm into the stool
            [3.0, 0.02, 0.0],  # on the open floor
        ]
    )
    expected = [0.05, -0.05, 0.01, -0.01, -0.05, 0.02]
    np.testing.assert_allclose(room.clearance(p), expected, atol=1e-9)
    assert room.clearance(p[None]).shape == (1, 6)
    d, n = room.nearest_surface(
        np.array([[1.5, 0.05, 0.0], [1.5, 0.70, 0.0], [1.5, 0.80, 0.0], [2.1, 0.73, 0.0]])
    )
    np.testing.assert_allclose(d, [0.05, 0.02, 0.05, 0.1], atol=1e-9)
    np.testing.assert_allclose(n, [[0, 1, 0], [0, -1, 0], [0, 1, 0], [1, 0, 0]], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    np.testing.assert_allclose(room.signed_distance(p), room.nearest_surface(p)[0])
    # Beyond the table top's edge (x = 2, y = 0.75): the normal points from the edge to
    # the point (a 3-4-5 triangle), not along the edge's pseudo-normal.
    d, n = room.nearest_surface(np.array([[2.03, 0.79, 0.0]]))
    np.testing.assert_allclose(d, [0.05], atol=1e-9)
    np.testing.assert_allclose(n, [[0.6, 0.8, 0.0]], atol=1e-9)


def test_compiled_surface_query_matches_numpy():
    """HeightMap.surface (compiled when numba is there) equals its numpy version bitwise,
    inside the grid, on its edges and outside (clamped)."""
    hm = Scene.compose(Scene.stairs(), Scene.ramp(origin=(-2.5, 0, 0)), resolution=257).heightmap()
    x0, z0, x1, z1 = hm.bounds
    x = np.concatenate([RNG.uniform(x0 - 1, x1 + 1, 3000), [x0, x1, x0, x1]])
    z = np.concatenate([RNG.uniform(z0 - 1, z1 + 1, 3000), [z0, z1, z1, z0]])
    h, n = hm.surface(x, z)
    h_ref, n_ref = hm._surface_numpy(x, z)
    np.testing.assert_array_equal(h, h_ref)
    np.testing.assert_allclose(n, n_ref, rtol=0, atol=1e-15)
    np.testing.assert_allclose(h, hm.height(x, z), rtol=0, atol=1e-12)
    np.testing.assert_allclose(n, hm.normal(x, z), rtol=0, atol=1e-12)


def test_bad_primitive_arguments():
    with pytest.raises(InputError, match="hi"):
        Scene.box((0, 0, 0), (1, -1, 1))
    with pytest.raises(InputError, match="direction"):
        Scene.stairs(direction=(0, 1, 0))
    with pytest.raises(InputError, match="n_steps"):
        Scene.stairs(n_steps=0)
    with pytest.raises(InputError, match="step_height"):
        Scene.stairs(step_height=float("nan"))
    with pytest.raises(InputError, match="angle"):
        Scene.ramp(angle=95)
    with pytest.raises(InputError, match="height"):
        Scene.flat(float("nan"))


# ------------------------------------------------------------- signed distance
def test_signed_distance_box_hand_cases():
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.5, 2.0])
    s = Scene.box(lo, hi)
    p = np.array(
        [
            [0.5, 0.8, 1.0],  # above the top: +0.3
            [0.5, 0.4, 1.0],  # inside, 0.1 below the top: -0.1
            [-0.2, 0.25, 1.0],  # beside the x = 0 wall: +0.2
            [0.5, 0.25, 0.05],  # inside near the z = 0 wall: -0.05
            [1.3, 0.9, 1.0],  # diagonal from the top edge: +0.5
            [1.3, 0.9, 2.4],  # diagonal from a corner
        ]
    )
    ref = [0.3, -0.1, 0.2, -0.05, 0.5, np.sqrt(0.09 + 0.16 + 0.16)]
    np.testing.assert_allclose(s.signed_distance(p), ref, atol=1e-9)
    # Random points, including near edges and corners, against the exact box SDF.
    q = RNG.uniform(-0.5, 2.5, (3000, 3)) * [0.7, 0.4, 1.0]
    np.testing.assert_allclose(s.signed_distance(q), box_sdf(q, lo, hi), atol=1e-9)
    assert s.signed_distance(q.reshape(30, 100, 3)).shape == (30, 100)


def test_signed_distance_sign_matches_contains_on_stairs():
    s = Scene.stairs(resolution=256)
    solid = s.meshes[0].mesh
    assert solid.is_watertight
    q = RNG.uniform([-1.2, 0.01, -0.3], [1.2, 0.9, 2.4], (2000, 3))
    d = s.meshes[0].signed_distance(q)
    inside = solid.contains(q)
    far = np.abs(d) > 1e-6
    np.testing.assert_array_equal((d < 0)[far], inside[far])


def test_signed_distance_consistent_with_heightmap_on_stairs():
    s = Scene.stairs(resolution=512)
    n = 3000
    x = RNG.uniform(-1.5, 1.5, n)
    z = RNG.uniform(-0.5, 2.7, n)
    h = s.height(x, z)
    y = h + RNG.uniform(0.0, 1.0, n)
    d = s.signed_distance(np.stack([x, y, z], 1))
    assert np.all(d <= y - h + 1e-6)
    # Directly above step centres (more than their clearance from any riser): equality.
    zc = np.array([0.15, 0.45, 0.75, 1.05])
    hc = np.array([0.17, 0.34, 0.51, 0.68])
    pc = np.stack([np.zeros(4), hc + 0.1, zc], 1)
    np.testing.assert_allclose(s.signed_distance(pc), 0.1, atol=1e-9)
    np.testing.assert_allclose(s.clearance(pc), 0.1, atol=1e-9)


def test_query_validation():
    s = Scene.stairs(resolution=64)
    with pytest.raises(InputError, match="points"):
        s.signed_distance([[0.0, np.nan, 0.0]])
    with pytest.raises(InputError, match="points"):
        s.signed_distance(np.zeros((4, 2)))
    with pytest.raises(InputError, match="x"):
        s.height([np.nan], [0.0])
    with pytest.raises(InputError, match="z"):
        Scene.flat().normal([0.0], [np.inf])


# ---------------------------------------------------------------- mesh files
def _write_test_mesh(path: Path, up: str = "y") -> trimesh.Trimesh:
    m = trimesh.util.concatenate(
        [
            trimesh.creation.box(bounds=[[-1, -0.1, -1], [1, 0.0, 1]]),
            trimesh.creation.icosphere(subdivisions=2, radius=0.3).apply_translation(
                [0.3, 0.2, -0.2]
            ),
        ]
    )
    out = m.copy()
    if up == "z":  # store it z-up: y-up (x, y, z) -> z-up (x, -z, y)
        out.vertices = m.vertices[:, [0, 2, 1]] * [1, -1, 1]
    out.export(path)
    return m


def test_from_mesh_raster_matches_raycast_and_up_axis(tmp_path):
    ref = _write_test_mesh(tmp_path / "y.obj")
    _write_test_mesh(tmp_path / "z.ply", up="z")
    sy = Scene.from_mesh(tmp_path / "y.obj", resolution=24)
    sz = Scene.from_mesh(tmp_path / "z.ply", up="z", resolution=24)
    np.testing.assert_allclose(sz.mesh.bounds, ref.bounds, atol=1e-6)
    raster = sy.heightmap(method="raster", cache=False).grid
    ray = sy.heightmap(resolution=(24, 24), margin=0.5, method="ray", cache=False).grid
    np.testing.assert_allclose(raster, sy.heightmap().grid)
    assert np.mean(np.abs(raster - ray) < 1e-6) > 0.97  # ties at silhouettes may differ
    np.testing.assert_allclose(sz.heightmap().grid, raster, atol=1e-6)
    assert sy.height(0.3, -0.2) == pytest.approx(0.5, abs=0.03)  # sphere top
    assert sy.height(-0.8, 0.8) == pytest.approx(0.0)
    ss = Scene.from_mesh(tmp_path / "y.obj", scale=2.0, resolution=24)
    np.testing.assert_allclose(ss.mesh.bounds, 2 * ref.bounds, atol=1e-6)


def test_heightmap_disk_cache_hit(tmp_path, monkeypatch):
    _write_test_mesh(tmp_path / "m.stl")
    s1 = Scene.from_mesh(tmp_path / "m.stl", resolution=32)
    hm1 = s1.heightmap()
    files = list((tmp_path / "cache" / "heightmaps").glob("*.npz"))
    assert [f.stem for f in files] == [hm1.key]
    mtime = files[0].stat().st_mtime_ns

    def boom(*a, **k):
        raise AssertionError("rebuilt instead of read from the cache")

    monkeypatch.setattr(Scene, "_build_grid", boom)
    s2 = Scene.from_mesh(tmp_path / "m.stl", resolution=32)
    hm2 = s2.heightmap()
    np.testing.assert_array_equal(hm1.grid, hm2.grid)
    assert files[0].stat().st_mtime_ns == mtime
    with pytest.raises(AssertionError):  # other settings -> other key -> rebuilt
        s2.heightmap(resolution=33)


@pytest.mark.parametrize(
    ("content", "field"),
    [
        (None, "file"),
        (b"", "file"),
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "faces"),
        (b"v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n", "vertices"),
    ],
)
def test_from_mesh_bad_input(tmp_path, content, field):
    path = tmp_path / "bad.obj"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(InputError) as err:
        Scene.from_mesh(path)
    assert err.value.field == field and str(path) in str(err.value)
    out = tmp_path / "out.npz"
    assert main(["scene", str(path), "--heightmap", str(out)]) == 2
    assert not out.exists()


def test_from_mesh_bad_options(tmp_path):
    _write_test_mesh(tmp_path / "m.obj")
    with pytest.raises(InputError, match="up"):
        Scene.from_mesh(tmp_path / "m.obj", up="x")
    with pytest.raises(InputError, match="scale"):
        Scene.from_mesh(tmp_path / "m.obj", scale=0)


# ----------------------------------------------------------------------- CLI
def test_cli_scene_stairs_and_mesh(tmp_path, capsys):
    out, png = tmp_path / "st.npz", tmp_path / "st.png"
    assert (
        main(["scene", "stairs", "--heightmap", str(out), "--resolution", "128", "--png", str(png)])
        == 0
    )
    text = capsys.readouterr().out
    assert "bounds" in text and "128 x 128" in text and "height range [0.000, 0.680]" in text
    hm = HeightMap.load(out)
    assert hm.resolution == (128, 128) and png.stat().st_size > 1000
    _write_test_mesh(tmp_path / "m.obj", up="z")
    out2 = tmp_path / "m.npz"
    assert (
        main(
            [
                "scene",
                str(tmp_path / "m.obj"),
                "--heightmap",
                str(out2),
                "--up",
                "z",
                "--resolution",
                "16",
                "--margin",
                "0.1",
            ]
        )
        == 0
    )
    assert HeightMap.load(out2).bounds == pytest.approx((-1.1, -1.1, 1.1, 1.1))
    bad = tmp_path / "bad.npz"
    assert main(["scene", "flat", "--heightmap", str(bad), "--resolution", "1"]) == 2
    assert not bad.exists()
    assert "resolution" in capsys.readouterr().err


def test_plot_heightmap(tmp_path):
    path = plot_heightmap(Scene.ramp(resolution=32).heightmap(), tmp_path / "r.png", "ramp")
    assert path.read_bytes()[:4] == b"\x89PNG"


# ------------------------------------------------------------------ real mesh
def _plateaus(h: np.ndarray, xs: np.ndarray, jump: float = 0.02, min_len: int = 4):
    """(x_start, x_end, height) of runs of nodes without a jump between neighbours."""
    edges = np.concatenate([[0], np.flatnonzero(np.abs(np.diff(h)) > jump) + 1, [len(h)]])
    return [
        (xs[a], xs[b - 1], float(np.median(h[a:b])))
        for a, b in itertools.pairwise(edges)
        if b - a >= min_len
    ]


def test_samurai_monastery_staircases():
    pybullet_data = pytest.importorskip(
        "pybullet_data", reason="needs pybullet's data (samurai mesh)"
    )
    path = Path(pybullet_data.getDataPath()) / "samurai_monastry.obj"
    if not path.is_file():
        pytest.skip("samurai_monastry.obj not shipped with this pybullet")
    s = Scene.from_mesh(path, resolution=256)  # y up, metres
    hm = s.heightmap()
    b = s.mesh.bounds
    assert hm.bounds == pytest.approx((b[0, 0] - 0.5, b[0, 2] - 0.5, b[1, 0] + 0.5, b[1, 2] + 0.5))
    assert hm.grid.min() == pytest.approx(b[0, 1], abs=1e-6)  # the courtyard ground
    # The west stairs and the stepped sunken courtyard along z = 0, from the
    # cloister floor (y ~ 3.0, x ~ -17.5) down to the courtyard (y ~ 0): found by
    # inspecting the mesh (horizontal faces at y 2.58, 2.37, 2.16, 1.93, 1.70,
    # 1.34, 1.00, 0.65, 0.38, 0.09).
    line = s.heightmap(resolution=(1024, 8), bounds=(-17.6, -0.3, -10.0, 0.3))
    steps = _plateaus(line.grid[:, 4], line.xs)
    heights = np.array([p[2] for p in steps])
    rises = -np.diff(heights)
    treads = np.array([p[1] - p[0] for p in steps[1:-1]])
    assert len(steps) >= 10
    assert np.all(rises > 0)  # monotonic descent towards the courtyard
    real = rises[rises > 0.15]  # the last drop to the ground is a 0.11 m curb
    assert len(real) >= 9
    assert np.all((real > 0.15) & (real < 0.4))  # physical step rises
    assert np.all(treads > 0.3)  # treads a foot can stand on
    # Per-flight consistency: the west flight's rises agree within 3 cm.
    west = rises[:5]
    assert np.ptp(west[1:]) < 0.03


def test_scene_from_triangles():
    # A 2 m x 2 m square at y = 0.5: the height map reads 0.5 on it.
    v = np.array([[-1, 0.5, -1], [1, 0.5, -1], [1, 0.5, 1], [-1, 0.5, 1]], float)
    f = np.array([[0, 2, 1], [0, 3, 2]])
    s = Scene.from_triangles(v, f, name="square")
    assert s.name == "square"
    assert s.height(np.array([0.0, 0.5]), np.array([0.0, -0.5])) == pytest.approx(0.5)
    with pytest.raises(InputError, match="faces"):
        Scene.from_triangles(v, np.array([[0, 1, 9]]))
    with pytest.raises(InputError, match="faces"):
        Scene.from_triangles(v, np.zeros((0, 3), int))
    with pytest.raises(InputError, match="vertices"):
        Scene.from_triangles(np.full((4, 3), np.nan), f)


def test_local_max_spreads_each_height_over_the_radius_by_hand() -> None:
    """A 0.3 m spike at one node of a 0.1 m grid: within 0.15 m (2 cells) every node
    sees it, beyond it none; the same map comes back for the same radius; a flat
    scene's highest surface near anywhere is its floor."""
    grid = np.zeros((11, 11))
    grid[5, 5] = 0.3
    hm = HeightMap((0.0, 0.0, 1.0, 1.0), (11, 11), grid)
    near = hm.local_max(0.15)
    expected = np.zeros((11, 11))
    expected[3:8, 3:8] = 0.3
    np.testing.assert_array_equal(near.grid, expected)
    assert hm.local_max(0.15) is near
    np.testing.assert_allclose(
        near.surface(np.array([0.35, 0.8]), np.array([0.7, 0.5]))[0], [0.3, 0.0]
    )
    np.testing.assert_array_equal(
        Scene.flat(0.2).highest_near(np.zeros(3), np.ones(3), 0.1), [0.2, 0.2, 0.2]
    )


# ------------------------------------------------------------------ file form
def test_scene_round_trips_through_arrays(tmp_path):
    """What a result file stores rebuilds the same geometry: every solid in order, the
    same heights and distances, the same height-map hash (so the disk cache hits)."""
    square = Scene.from_triangles(
        np.array([[-1, 0.5, -1], [1, 0.5, -1], [1, 0.5, 1], [-1, 0.5, 1]], float),
        np.array([[0, 2, 1], [0, 3, 2]]),
        name="square",
    )
    scenes = [
        Scene.flat(0.25, size=20.0),
        Scene.stairs(origin=(0.3, 0.1, 1.0), direction=(1.0, 0.0, 1.0), resolution=256),
        Scene.compose(Scene.flat(), Scene.box((0, 0, 0), (0.4, 0.45, 0.4), yaw=0.3), square),
    ]
    pts = RNG.uniform([-1.5, -0.2, -1.5], [2.5, 1.0, 2.5], (500, 3))
    for scene in scenes:
        np.savez(tmp_path / "s.npz", **scene.to_arrays())
        with np.load(tmp_path / "s.npz", allow_pickle=False) as data:
            back = Scene.from_arrays(data, "s.npz")
        assert back is not None
        assert (back.name, back.resolution, back.margin) == (
            scene.name,
            scene.resolution,
            scene.margin,
        )
        assert [type(s) for s in back.solids] == [type(s) for s in scene.solids]
        assert [f.size for f in back.floors] == [f.size for f in scene.floors]
        assert [m.kind for m in back.meshes] == [m.kind for m in scene.meshes]
        grid = ((64, 64), 0.5, scene.default_bounds())
        assert back.content_hash(*grid) == scene.content_hash(*grid)
        np.testing.assert_array_equal(back.signed_distance(pts), scene.signed_distance(pts))
        np.testing.assert_array_equal(
            back.height(pts[:, 0], pts[:, 2]), scene.height(pts[:, 0], pts[:, 2])
        )
    assert Scene.from_arrays({"fps": np.asarray(30.0)}) is None


def test_scene_from_arrays_names_what_is_wrong():
    good = Scene.compose(Scene.flat(), Scene.box((0, 0, 0), (1, 1, 1))).to_arrays()
    cases = {
        "scene_faces": {**good, "scene_faces": good["scene_faces"][:-1]},
        "scene": {**good, "scene": np.asarray("{not json")},
        "indices": {**good, "scene_faces": good["scene_faces"] + 100},
    }
    for case, data in cases.items():
        with pytest.raises(InputError, match=r"bad\.npz.*'scene'") as err:
            Scene.from_arrays(data, "bad.npz")
        assert "expected" in str(err.value), case
    missing = {k: v for k, v in good.items() if k != "scene_vertices"}
    with pytest.raises(InputError, match="scene_vertices"):
        Scene.from_arrays(missing, "bad.npz")


def test_clearance_beside_a_solid_is_measured_out_through_its_side() -> None:
    """With ``beside_depth``, a point more than that below a box's top and nearer its
    side than its top has the clearance of the spot just outside the side; a point
    nearer the top, or shallower, keeps its depth below the top."""
    scene = Scene.compose(Scene.flat(), Scene.box((0.0, 0.0, 0.0), (0.5, 0.4, 0.5)))
    p = np.array(
        [
            [0.48, 0.15, 0.25],  # 2 cm inside the +x side, 15 cm above the floor
            [0.30, 0.15, 0.48],  # 2 cm inside the +z side
            [0.48, 0.00, 0.25],  # 2 cm inside the side, on the floor
            [0.48, -0.02, 0.25],  # the same, 2 cm into the floor
            [0.25, 0.28, 0.25],  # centre, 12 cm below the top: the sides are 25 cm away
            [0.48, 0.35, 0.25],  # 5 cm below the top: shallower than beside_depth
            [0.80, 0.10, 0.25],  # outside, above the floor
        ]
    )
    np.testing.assert_allclose(
        scene.clearance(p), [-0.25, -0.25, -0.4, -0.42, -0.12, -0.05, 0.1], atol=1e-9
    )
    np.testing.assert_allclose(
        scene.clearance(p, beside_depth=0.1), [0.15, 0.15, 0.0, -0.02, -0.12, -0.05, 0.1], atol=1e-9
    )
    # The rule looks 30 cm sideways (BESIDE_REACH): 25 cm inside a 1 m box's side is
    # beside it, 35 cm inside is sunk 90 cm.
    tall = Scene.compose(Scene.flat(), Scene.box((0.0, 0.0, 0.0), (2.0, 1.0, 2.0)))
    inside = np.array([[1.75, 0.1, 1.0], [1.65, 0.1, 1.0]])
    np.testing.assert_allclose(tall.clearance(inside, beside_depth=0.1), [0.1, -0.9], atol=1e-9)
    flat = Scene.flat()
    np.testing.assert_allclose(flat.clearance(p, beside_depth=0.1), p[:, 1], atol=1e-12)


def test_the_way_out_of_a_turned_box_points_through_its_side() -> None:
    """``Scene.way_out`` on the floor 3 cm inside a box turned by 30 deg: out by the
    first ring past the side (4 cm), along the side's normal to within the ring's
    resolution (the mean of the 16 directions that are out: 3.75 deg here)."""
    yaw = np.radians(30.0)
    scene = Scene.compose(Scene.flat(), Scene.box((0.0, 0.0, 0.0), (1.0, 0.4, 1.0), yaw=yaw))
    normal = np.array([np.cos(yaw), 0.0, -np.sin(yaw)])  # the +x side, turned
    p = np.array([0.5, 0.01, 0.5]) + 0.47 * normal
    found, r, u, c = scene.way_out(p[None], scene.clearance(p[None]), 0.01)
    assert found[0] and r[0] == pytest.approx(0.04)
    assert np.degrees(np.arccos(u[0] @ normal)) < 5.0
    assert c[0] == pytest.approx(0.01, abs=1e-9)
    # Nowhere to go within the reach: not found, the clearance kept.
    wide = Scene.compose(Scene.flat(), Scene.box((0.0, 0.0, 0.0), (2.0, 1.0, 2.0)))
    q = np.array([[1.0, 0.01, 1.0]])
    found, r, u, c = wide.way_out(q, wide.clearance(q), 0.01)
    assert not found[0] and r[0] == 0.0 and not u.any() and c[0] == pytest.approx(-0.99)


def test_clearance_before_a_riser_is_the_surface_not_the_blend() -> None:
    """The bilinear map spreads a riser over one cell: a toe 0.4 mm in front of it read
    9.4 cm deep (and every metric counted it). Over such a cell the mesh's top decides."""
    s = Scene.stairs(origin=(0.0, 0.0, 2.5))  # first riser at z = 2.5, 0.17 m high
    z = np.array([2.4996, 2.5004, 2.6, 2.0])
    x = np.zeros(4)
    np.testing.assert_allclose(s.exact_height(x, z), [0.0, 0.17, 0.17, 0.0], atol=1e-12)
    assert 0.0 < s.height(0.0, 2.4996) < 0.17  # the blend the map holds
    p = np.c_[x, np.full(4, 0.028), z]
    np.testing.assert_allclose(s.clearance(p), [0.028, 0.028 - 0.17, 0.028 - 0.17, 0.028])
    np.testing.assert_allclose(s.signed_distance(p[:1]), [0.0004], atol=1e-9)
    # Away from risers the map and the surface agree; a ramp is not a riser.
    ramp = Scene.ramp()
    q = np.array([[0.3, 0.5, 0.7]])
    assert ramp.clearance(q)[0] == pytest.approx(0.5 - ramp.height(0.3, 0.7))
    # No floor: what nothing covers is the ground the meshes stand on.
    box = Scene.box((0, 0, 0), (1, 0.5, 1))
    np.testing.assert_allclose(
        box.exact_height(np.array([0.5, 3.0]), np.array([0.5, 0.5])), [0.5, 0.0]
    )


def test_a_height_map_too_fine_to_hold_is_refused() -> None:
    from physdyn.scene import MAX_RESOLUTION

    with pytest.raises(InputError, match=f"at most {MAX_RESOLUTION} nodes per axis"):
        Scene.stairs().heightmap(resolution=100_000)


def test_a_solid_wound_inside_out_is_turned_outward() -> None:
    """The signed distance takes its sign from the winding: an inverted box would put the
    air around it inside; it is turned outward with a warning, and answers as the box
    does. A sheet of degenerate (zero-area) triangles is refused."""
    import trimesh

    box = trimesh.creation.box(bounds=[[-1.0, 0.0, -1.0], [1.0, 0.4, 1.0]])
    right = Scene.from_triangles(box.vertices, box.faces)
    inverted = box.copy()
    inverted.invert()
    with pytest.warns(UserWarning, match="1 closed part of the mesh .* wound inside out"):
        fixed = Scene.from_triangles(inverted.vertices, inverted.faces)
    pts = np.array([[0.0, 0.5, 0.0], [1.5, 0.1, 0.0], [0.0, 0.3, 0.0]])  # above, beside, inside
    np.testing.assert_allclose(fixed.signed_distance(pts), right.signed_distance(pts), atol=1e-9)
    assert right.signed_distance(pts)[1] > 0.4  # beside the box: outside by its distance
    line = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    with pytest.raises(InputError, match="only degenerate faces"):
        Scene.from_triangles(line, np.array([[0, 1, 2]]))


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (lambda: Scene.stairs(n_steps=float("nan")), "n_steps"),
        (lambda: Scene.stairs(n_steps=None), "n_steps"),
        (lambda: Scene.stairs(step_height="a"), "step_height"),
        (lambda: Scene.stairs(origin="abc"), "origin"),
        (lambda: Scene.flat("a"), "height"),
        (lambda: Scene.from_spec(None), "spec"),
        (lambda: Scene.from_mesh(None), "path"),
        (lambda: Scene.from_spec("flat", up="z"), "up, scale"),
        (lambda: Scene.from_triangles(np.eye(3), np.array([[0.0, 1, 2]])), "faces"),
    ],
)
def test_scene_builders_refuse_wrong_types_with_one_error(build, field) -> None:
    with pytest.raises(InputError) as err:
        build()
    assert err.value.field == field, str(err.value)


def test_a_large_height_map_build_shows_its_progress(monkeypatch, capsys) -> None:
    """Over PROGRESS_CANDIDATES (triangle, node) candidates a bar counts them on stderr
    (shown on a terminal; forced here), and the heights are the sphere's."""
    import trimesh

    from physdyn import progress, scene

    shown = []

    def forced(total: int, desc: str, unit: str = "it", enabled: bool | None = None):
        shown.append(desc)
        return progress.progress_bar(total, desc, unit, True)

    monkeypatch.setattr(scene, "progress_bar", forced)
    monkeypatch.setattr(scene, "PROGRESS_CANDIDATES", 2e6)
    ball = trimesh.creation.icosphere(subdivisions=4, radius=2.0)
    small = Scene.from_triangles(ball.vertices, ball.faces, resolution=256)
    small.height(np.zeros(1), np.zeros(1))
    assert not shown  # a small build: no bar
    big = Scene.from_triangles(ball.vertices, ball.faces, resolution=1024)
    h = big.height(np.array([0.0, 0.5]), np.array([0.0, 0.0]))
    assert shown == ["height map"] and "height map: 100%" in capsys.readouterr().err
    np.testing.assert_allclose(h, [2.0, np.sqrt(4.0 - 0.25)], atol=0.01)


def test_a_height_map_file_with_odd_arrays_is_refused(tmp_path) -> None:
    good = Scene.flat().heightmap(resolution=8)
    path = good.save(tmp_path / "hm.npz")
    data = dict(np.load(path))
    for edit, field in (
        ({"resolution": np.array([8.5, 8.0])}, "resolution"),
        ({"grid": data["grid"].astype(complex)}, "grid"),
        ({"bounds": np.array([-1e308, -1.0, 1e308, 1.0])}, "bounds"),
    ):
        np.savez(tmp_path / "bad.npz", **{**data, **edit})
        with pytest.raises(InputError) as err:
            HeightMap.load(tmp_path / "bad.npz")
        assert err.value.field == field and str(tmp_path / "bad.npz") in str(err.value)
    assert HeightMap.load(path).resolution == good.resolution
