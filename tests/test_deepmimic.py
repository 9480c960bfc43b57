"""DeepMimic clips: the humanoid's kinematics against pybullet, the SMPL retarget, loops."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import physdyn
from physdyn import formats
from physdyn.cli import main as cli_main
from physdyn.errors import InputError
from physdyn.formats import deepmimic
from physdyn.formats._smpl import JOINT_NAMES, PARENTS

pybullet_data = pytest.importorskip(
    "pybullet_data", reason="pybullet (test extra) ships the DeepMimic clips"
)
MOTIONS = Path(pybullet_data.getDataPath()) / "data" / "motions"


def clip(name: str) -> Path:
    return MOTIONS / f"humanoid3d_{name}.txt"


def _frames(name: str) -> np.ndarray:
    return np.asarray(json.loads(clip(name).read_text())["Frames"])


def test_humanoid_kinematics_match_pybullet():
    """Our forward kinematics of the humanoid against pybullet's of its URDF."""
    pb = pytest.importorskip("pybullet")
    F = _frames("run")
    m = formats.read(clip("run"))
    client = pb.connect(pb.DIRECT)
    try:
        robot = pb.loadURDF(
            str(Path(pybullet_data.getDataPath()) / "humanoid" / "humanoid.urdf"),
            globalScaling=0.25,
            physicsClientId=client,
        )
        index = {
            pb.getJointInfo(robot, i, physicsClientId=client)[1].decode(): i
            for i in range(pb.getNumJoints(robot, physicsClientId=client))
        }
        worst = 0.0
        for t in range(0, len(F), 4):
            w, x, y, z = F[t, 4:8]
            pb.resetBasePositionAndOrientation(
                robot, F[t, 1:4].tolist(), [x, y, z, w], physicsClientId=client
            )
            col = 8
            for name, _, k in deepmimic.JOINTS[1:]:
                if k == 4:
                    w, x, y, z = F[t, col : col + 4]
                    value = [x, y, z, w]
                elif k == 1:
                    value = [F[t, col]]
                else:
                    continue
                pb.resetJointStateMultiDof(robot, index[name], value, physicsClientId=client)
                col += k
            for smpl, dm in (("left_knee", "left_knee"), ("right_elbow", "right_elbow")):
                ref = pb.getLinkState(
                    robot, index[dm], computeForwardKinematics=True, physicsClientId=client
                )[4]
                j = JOINT_NAMES.index(smpl)
                worst = max(worst, float(np.linalg.norm(m.joints[t, j] - ref)))
            # The wrist (a fixed joint) closes the arm chain.
            ref = pb.getLinkState(
                robot, index["left_wrist"], computeForwardKinematics=True, physicsClientId=client
            )[4]
            worst = max(worst, float(np.linalg.norm(m.joints[t, 20] - ref)))
    finally:
        pb.disconnect(client)
    assert worst < 1e-5, worst  # pybullet computes in float32


def test_read_and_retarget():
    path = clip("walk")
    assert formats.detect_format(path) == "deepmimic"
    m = formats.read(path)
    F = _frames("walk")
    assert m.n_frames == len(F) and m.fps == pytest.approx(1 / F[0, 0])
    J = m.joints
    bones = np.linalg.norm(J[:, 1:] - J[:, list(PARENTS[1:])], axis=-1)
    assert np.ptp(bones, axis=0).max() < 2e-3  # joints placed in different frames
    # The retargeted poses drive a body of the clip's bone lengths onto its joints.
    body = physdyn.Humanoid.from_joints(J)
    q = body.q_from_smpl(m.poses, m.pelvis)
    P = body.point_positions(q)
    legs = [JOINT_NAMES.index(n) for n in ("left_knee", "right_ankle", "left_foot")]
    assert np.abs(P[:, legs] - J[:, legs]).max() < 0.03
    # Flat foot in stance: the SMPL heel and toe points both on the humanoid's sole
    # (ANKLE_RISE); without it the heel hung 2 cm under the toe.
    sole = P[:, 24:, 1]
    stance = sole[:, 0] - sole.min() < 0.005  # left heel down
    assert stance.sum() >= 5
    assert np.median(np.abs(sole[stance, 1] - sole[stance, 0])) < 0.003


def test_loop_continues_position_and_heading():
    one = formats.read(clip("run"))
    three = formats.read(clip("run"), cycles=3)
    T = one.n_frames
    assert three.n_frames == 3 * (T - 1) + 1
    # Each copy repeats the clip's poses below the pelvis...
    np.testing.assert_allclose(three.poses[T - 1 : 2 * T - 2, 1:], one.poses[:-1, 1:], atol=1e-9)
    # ... continuing from where the previous ended: no jump at the seams larger
    # than the clip's own largest pelvis step.
    step = np.linalg.norm(np.diff(three.pelvis, axis=0), axis=1)
    assert step.max() <= 1.2 * np.linalg.norm(np.diff(one.pelvis, axis=0), axis=1).max()
    travel = np.linalg.norm(one.pelvis[-1, [0, 2]] - one.pelvis[0, [0, 2]])
    total = np.linalg.norm(three.pelvis[-1, [0, 2]] - three.pelvis[0, [0, 2]])
    assert total == pytest.approx(3 * travel, rel=0.05)  # a nearly straight run


def test_bad_clips(tmp_path):
    with pytest.raises(InputError, match="Loop"):
        formats.read(clip("kick"), cycles=2)  # "Loop": "none"
    with pytest.raises(InputError, match="cycles"):
        formats.read(clip("walk"), cycles=0)
    F = _frames("walk")
    bad = tmp_path / "short_rows.txt"
    bad.write_text(json.dumps({"Loop": "wrap", "Frames": F[:, :40].tolist()}))
    with pytest.raises(InputError, match=r"Frames.*44 numbers.*\(39, 40\)"):
        formats.read(bad)
    uneven = F.copy()
    uneven[3, 0] *= 2
    bad.write_text(json.dumps({"Loop": "wrap", "Frames": uneven.tolist()}))
    with pytest.raises(InputError, match="frame duration"):
        formats.read(bad)
    bad.write_text('{"Loop": "wrap", "Frames": [1, 2')
    with pytest.raises(InputError, match="DeepMimic JSON"):
        formats.read(bad, format="deepmimic")


def test_cli_refines_a_clip(tmp_path, capsys):
    out = tmp_path / "jump.npz"
    assert cli_main(["refine", str(clip("jump")), "--out", str(out)]) == 0
    result = physdyn.RefinedMotion.load(out)
    assert result.q.shape[0] == formats.read(clip("jump")).n_frames
    # The jumps' flight shows in the physics line: frames without a push, and the
    # root residual that holds the body there.
    printed = capsys.readouterr().out
    assert "smoothed:" not in printed  # motion capture is refined as it is
    line = next(x for x in printed.splitlines() if x.startswith("physics:"))
    d = result.physics()
    assert d["airborne_share"] > 0.05
    assert f"in the {d['airborne_share']:.0%} of frames where no foot pushes" in line
    assert f"{d['root_force_airborne']:.0f} N" in line
    bad = tmp_path / "bad.txt"
    bad.write_text('{"Frames": [[0.1, 2]]}')
    assert cli_main(["refine", str(bad), "--out", str(tmp_path / "x.npz")]) == 2
    assert "Frames" in capsys.readouterr().err
    assert not (tmp_path / "x.npz").exists()
    # The clip stores its frame rate: --fps is refused by name.
    assert cli_main(["refine", str(clip("jump")), "--fps", "30", "--out", str(out)]) == 2
    assert "'fps'" in capsys.readouterr().err
