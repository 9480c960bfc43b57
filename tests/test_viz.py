"""The MeshCat viewer export, the diagnostic plots and ``physdyn view`` (fast, offline)."""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from physdyn.body import Humanoid
from physdyn.cli import main
from physdyn.errors import InputError
from physdyn.skeleton import JOINT_NAMES

FPS = 30.0


@pytest.fixture(scope="module")
def body() -> Humanoid:
    return Humanoid.default()


def synthetic(body: Humanoid, T: int = 36, fps: float = FPS) -> dict[str, np.ndarray]:
    """Rest pose walking forward in z, knees bending in turn, forces consistent with labels."""
    q = np.tile(body.rest_q(), (T, 1))
    t = np.arange(T) / fps
    q[:, 2] += 0.8 * t
    q[:, 1] += 0.02 * np.sin(2 * np.pi * t)
    bend = 0.3 * (1 - np.cos(2 * np.pi * t))
    for side, ang in (("left", bend), ("right", bend[::-1])):
        k = body.q_slices[JOINT_NAMES.index(f"{side}_knee")]
        q[:, k] = Rotation.from_rotvec(np.outer(ang, [1.0, 0.0, 0.0])).as_quat()
    left = np.sin(2 * np.pi * t) > 0
    labels = np.zeros((T, 4))
    labels[:, :2] = left[:, None]
    labels[:, 2:] = ~left[:, None]
    forces = np.zeros((T, 4, 3))
    forces[:, :, 1] = labels * body.total_mass * 9.81 / 2
    tau = np.zeros((T, 75))
    tau[:, 1] = 5.0 * np.sin(t)
    status = np.zeros(T, dtype=int)
    status[3::7] = 2
    return {
        "q": q,
        "fps": np.float64(fps),
        "contact_forces": forces,
        "contact_labels": labels,
        "tau": tau,
        "status": status,
        "solve_time": 0.002 + 0.001 * np.abs(np.sin(t)),
    }


def decode_commands(html: str) -> list[dict]:
    import umsgpack

    block = re.search(r"var commands = \[(.*?)\];", html, re.S)
    assert block, "no embedded command list"
    cmds = re.findall(r'"([A-Za-z0-9+/=]+)"', block.group(1))
    return [umsgpack.unpackb(base64.b64decode(c)) for c in cmds]


def manifest(html: str) -> dict:
    m = re.search(
        r'<script type="application/json" id="physdyn-manifest">(.*?)</script>', html, re.S
    )
    assert m
    return json.loads(m.group(1))


def test_export_html_self_contained_with_animation(tmp_path: Path, body: Humanoid) -> None:
    from physdyn import viz

    r = synthetic(body)
    ref = r["q"].copy()
    ref[:, 0] += 0.05
    out = viz.view_result(r, body, None, reference_q=ref, gt_q=r["q"], out=tmp_path / "v.html")
    html = out.read_text()
    assert out.stat().st_size > 500_000  # the meshcat bundle is inlined
    assert not re.search(r"<script[^>]+src=", html), "external script"
    assert "http://" not in html.replace("http://www.w3.org", "")
    assert "MeshCat.Viewer" in html and "handle_command_bytearray" in html

    info = manifest(html)
    T = r["q"].shape[0]
    assert info["frames"] == T and info["display_frames"] == T
    for seg in body.segments:
        for name in ("body", "reference", "gt"):
            assert f"{name}/{seg.name}" in info["nodes"]

    cmds = decode_commands(html)
    types = [c["type"] for c in cmds]
    assert types.count("set_animation") == 1
    anim = next(c for c in cmds if c["type"] == "set_animation")
    assert anim["options"]["play"] is False
    paths = {a["path"]: a["clip"] for a in anim["animations"]}
    for seg in body.segments:
        clip = paths[f"/meshcat/physdyn/body/{seg.name}"]
        tracks = {t["name"]: t for t in clip["tracks"]}
        assert len(tracks[".position"]["keys"]) == T
        assert len(tracks[".quaternion"]["keys"]) == T
        assert f"/meshcat/physdyn/gt/{seg.name}" in paths
    arrow = {t["name"]: t for t in paths["/meshcat/physdyn/forces/left_heel"]["tracks"]}
    vis = [k["value"] for k in arrow[".visible"]["keys"]]
    np.testing.assert_array_equal(vis, r["contact_labels"][:, 0] > 0.5)
    shaft = {t["name"]: t for t in paths["/meshcat/physdyn/forces/left_heel/shaft"]["tracks"]}
    assert ".scale" in shaft
    # The root residual (tau[:, 1] = 5 sin t N along the upright base's y) at the pelvis,
    # shown where it reaches min_force (1 N), its shaft as long as the force.
    assert info["root_force"] is True
    residual = {t["name"]: t for t in paths["/meshcat/physdyn/residual/root"]["tracks"]}
    vis = [k["value"] for k in residual[".visible"]["keys"]]
    np.testing.assert_array_equal(vis, np.abs(r["tau"][:, 1]) >= 1.0)
    at = np.array([k["value"] for k in residual[".position"]["keys"]])
    np.testing.assert_allclose(at, r["q"][:, :3], atol=1e-5)  # tracks keep 5 decimals
    shaft = {t["name"]: t for t in paths["/meshcat/physdyn/residual/root/shaft"]["tracks"]}
    length = np.array([k["value"][1] for k in shaft[".scale"]["keys"]])
    expect = np.maximum(np.abs(r["tau"][:, 1]) * 0.001 - 0.06, 1e-4)  # minus the head
    np.testing.assert_allclose(length, expect, atol=1e-5)
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    assert "/meshcat/physdyn/scene" in objects and "/meshcat/physdyn/floor_grid" in objects
    assert "/meshcat/physdyn/body/left_knee/capsule/cylinder" in objects
    assert "/meshcat/physdyn/body/pelvis/box" in objects
    root = next(c for c in cmds if c["type"] == "set_transform" and c["path"] == "/meshcat/physdyn")
    M = np.array(root["matrix"]).reshape(4, 4).T  # column-major
    np.testing.assert_allclose(M[:3, :3] @ [0, 1, 0], [0, 0, 1], atol=1e-6)  # y up -> z up


def test_subsampling_and_scene_mesh(tmp_path: Path, body: Humanoid) -> None:
    import trimesh

    from physdyn import viz

    frames, clip_fps = viz.display_frames(241, 120.0, 30.0)
    assert clip_fps == 30.0 and frames[-1] == 240 and len(frames) == 61
    r = synthetic(body, T=50, fps=100.0)
    box = trimesh.creation.box(bounds=[[-1, -0.1, -1], [1, 0.0, 2]])
    out = viz.export_html(r["q"], 100.0, body, tmp_path / "s.html", box, max_fps=25.0)
    info = manifest(out.read_text())
    assert info["display_fps"] == 25.0 and info["display_frames"] == 14  # 0, 4, ..., 48, 49
    assert info["forces"] is False and info["root_force"] is False
    with pytest.raises(InputError, match="root_force"):
        viz.export_html(r["q"], 100.0, body, tmp_path / "x.html", root_force=np.zeros((50, 6)))


def test_scene_object(tmp_path: Path, body: Humanoid) -> None:
    from physdyn import viz
    from physdyn.scene import Scene

    r = synthetic(body, T=6)
    out = viz.view_result(r, body, Scene.stairs(origin=(0, 0, 1.0)), out=tmp_path / "st.html")
    cmds = decode_commands(out.read_text())
    scene = next(c for c in cmds if c["path"] == "/meshcat/physdyn/scene")
    assert scene["object"]["geometries"][0]["type"] == "BufferGeometry"


def test_result_arrays_inputs(tmp_path: Path, body: Humanoid) -> None:
    from physdyn.viz import result_arrays

    r = synthetic(body, T=5)
    np.savez(tmp_path / "r.npz", **r)
    a = result_arrays(tmp_path / "r.npz")
    assert a["q"].shape == (5, 99) and a["fps"] == FPS and a["status"].dtype == np.int64

    class Obj:
        q, fps, tau = r["q"], FPS, r["tau"]

    assert "tau" in result_arrays(Obj()) and "contact_forces" not in result_arrays(Obj())
    with np.load(tmp_path / "r.npz") as data:
        assert result_arrays(data)["contact_forces"].shape == (5, 4, 3)
    poses, pelvis = body.smpl_from_q(r["q"])
    motion = {"poses": poses, "pelvis": pelvis, "fps": FPS}
    np.testing.assert_allclose(
        body.joint_positions(result_arrays(motion, body)["q"]),
        body.joint_positions(r["q"]),
        atol=1e-9,
    )
    with pytest.raises(InputError, match="field 'q'"):
        result_arrays(motion)  # no body to convert poses
    with pytest.raises(InputError, match="field 'fps'"):
        result_arrays({"q": r["q"]})
    with pytest.raises(InputError, match="contact_forces"):
        result_arrays({**r, "contact_forces": np.zeros((5, 3))})
    with pytest.raises(InputError, match="no such file"):
        result_arrays(tmp_path / "missing.npz")


def test_plots(tmp_path: Path, body: Humanoid) -> None:
    from matplotlib.image import imread

    from physdyn import viz
    from physdyn.scene import Scene

    r = synthetic(body)
    paths = viz.plot_all(r, body, Scene.flat(), tmp_path / "plots")
    assert set(paths) == {"contact_forces", "clearance", "root_residual", "solve_time"}
    for p in paths.values():
        assert p.stat().st_size > 5000
        img = imread(p)
        assert img.shape[:2] == (400, 1000)
        assert img[..., :3].std() > 0.02  # something is drawn
    # the array functions on their own; scene None = floor at y = 0
    feet = body.point_positions(r["q"])[:, 24:]
    p = viz.plot_clearance(feet, None, FPS, tmp_path / "c.png")
    assert imread(p).shape[:2] == (400, 1000)
    with pytest.raises(InputError):
        viz.plot_contact_forces(np.zeros((5, 3)), None, FPS, 70.0, tmp_path / "x.png")


def test_root_residual_plot_shades_the_frames_no_foot_pushes(tmp_path: Path) -> None:
    from matplotlib.image import imread

    from physdyn import viz

    T, mass = 60, 70.0
    tau = np.zeros((T, 75))
    tau[:, 1] = 300.0
    forces = np.zeros((T, 4, 3))
    forces[:, 0, 1] = mass * 9.81
    forces[20:40] = 0.0  # a flight: only the residual holds the body
    plain = imread(viz.plot_root_residual(tau, FPS, mass, tmp_path / "a.png"))[..., :3]
    shaded = imread(viz.plot_root_residual(tau, FPS, mass, tmp_path / "b.png", forces))[..., :3]

    def orange(img: np.ndarray) -> np.ndarray:  # light orange: red up, blue down
        return (img[..., 0] > 0.95) & (img[..., 0] - img[..., 2] > 0.1)

    # A third of the time axis (about 300 of ~900 plot columns, 300 px high).
    assert orange(shaded).sum() > 50_000 and not orange(plain).any()
    with pytest.raises(InputError, match="contact_forces"):
        viz.plot_root_residual(tau, FPS, mass, tmp_path / "c.png", forces[:10])


def test_plot_comparison(tmp_path: Path, body: Humanoid) -> None:
    from matplotlib.image import imread

    from physdyn import viz

    r = synthetic(body)
    pts = body.point_positions(r["q"])
    gt, gt_feet = pts[:, :24], pts[:, 24:]
    sunk = gt - np.array([0.0, 0.03, 0.0])  # a prediction 3 cm inside the floor
    paths = viz.plot_comparison(
        {"sunk": sunk, "exact": gt},
        gt,
        FPS,
        tmp_path / "cmp",
        feet={"exact": gt_feet},
        gt_feet=gt_feet,
    )
    assert set(paths) == {"trajectories", "foot_sliding", "foot_clearance"}
    for p in paths.values():
        img = imread(p)
        assert img.shape[:2] == (400, 1000) and img[..., :3].std() > 0.02
    with pytest.raises(InputError, match="rows"):
        viz.plot_comparison({}, gt, FPS, tmp_path / "x")
    with pytest.raises(InputError, match="sunk"):
        viz.plot_comparison({"sunk": sunk[:-1]}, gt, FPS, tmp_path / "x")


def test_cli_view(tmp_path: Path, body: Humanoid, capsys: pytest.CaptureFixture[str]) -> None:
    r = synthetic(body, T=12)
    np.savez(tmp_path / "r.npz", **r)
    poses, pelvis = body.smpl_from_q(r["q"])
    np.savez(tmp_path / "in.npz", poses=poses, pelvis=pelvis + [0.1, 0, 0], fps=FPS)
    html = tmp_path / "viewer.html"
    rc = main(
        [
            "view",
            str(tmp_path / "r.npz"),
            "--reference",
            str(tmp_path / "in.npz"),
            "--scene",
            "flat",
            "--out",
            str(html),
            "--plots",
            str(tmp_path / "plots"),
        ]
    )
    assert rc == 0 and html.is_file()
    out = capsys.readouterr().out
    assert str(html) in out and "clearance.png" in out
    assert "reference" in manifest(html.read_text())["overlays"]

    # a motion file (poses, pelvis, fps) alone is viewable
    assert main(["view", str(tmp_path / "in.npz"), "--out", str(tmp_path / "m.html")]) == 0
    assert "(12 frames at 30 Hz, " in capsys.readouterr().out  # all of them shown

    # --max-fps subsamples, and the line says what is shown; a BVH is a ground truth
    from physdyn.formats import bvh
    from physdyn.motion import Motion

    bvh.write_bvh(tmp_path / "gt.bvh", Motion(poses=poses, pelvis=pelvis, fps=FPS))
    argv = ["view", str(tmp_path / "r.npz"), "--gt", str(tmp_path / "gt.bvh"), "--max-fps", "10"]
    assert main([*argv, "--out", str(html)]) == 0
    assert "(12 frames at 30 Hz, shown as 5 at 10 Hz, " in capsys.readouterr().out
    assert "gt" in manifest(html.read_text())["overlays"]

    assert main(["view", str(tmp_path / "nope.npz"), "--out", str(tmp_path / "x.html")]) == 2
    assert "no such file" in capsys.readouterr().err
    np.savez(tmp_path / "bad.npz", q=r["q"])
    assert main(["view", str(tmp_path / "bad.npz"), "--out", str(tmp_path / "x.html")]) == 2
    err = capsys.readouterr().err
    assert "bad.npz" in err and "'fps'" in err
    assert not (tmp_path / "x.html").exists()


def test_serve_live_server_shuts_down(body: Humanoid) -> None:
    pytest.importorskip("tornado")
    from physdyn import viz

    r = synthetic(body, T=4)
    live = viz.serve(r["q"], FPS, body, contact_forces=r["contact_forces"])
    try:
        assert live.url.startswith("http://127.0.0.1:")
        proc = live.vis.window.server_proc
        assert proc.poll() is None
    finally:
        live.close()
    assert proc.poll() is not None


def test_cli_view_puts_the_input_where_refine_put_it(tmp_path: Path, capsys) -> None:
    """A result refined on ``--scene auto`` is levelled onto its floor; the input track
    given as ``--reference`` (with the same ``--focal``) is moved there too, by the
    result's ``input_frame``, instead of standing a metre away in its camera frame."""
    from conftest import shared_file

    import physdyn
    from physdyn.cli import _overlay_motion

    pkl = str(shared_file("estimator/phalp_walk.pkl"))
    out = tmp_path / "w.npz"
    assert main(["refine", pkl, "--focal", "1500", "-o", str(out)]) == 0
    result = physdyn.RefinedMotion.load(out)
    assert result.input_frame is not None
    capsys.readouterr()
    moved = _overlay_motion(pkl, 1500.0, result.input_frame)
    raw = _overlay_motion(pkl, 1500.0)
    gap = {
        name: float(np.nanmedian(np.linalg.norm(m.pelvis - result.pelvis, axis=1)))
        for name, m in (("moved", moved), ("raw", raw))
    }
    assert gap["moved"] < 0.15 and gap["raw"] > 0.8, gap  # measured 0.08 and 1.10 m
    said = capsys.readouterr().out
    assert "moved into the result's world" in said and "--focal" not in said
    html = tmp_path / "v.html"
    assert main(["view", str(out), "--reference", pkl, "-o", str(html)]) == 0
    assert "the video's diagonal in pixels: give --focal as to refine" in capsys.readouterr().out
    assert "reference" in manifest(html.read_text())["overlays"]
