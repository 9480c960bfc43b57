from __future__ import annotations

import pickle
import re
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from physdyn import formats, frontend
from physdyn.errors import InputError
from physdyn.formats import amass, bvh, csv, phalp, trajectory
from physdyn.formats._smpl import PARENTS, fk, rest_offsets
from physdyn.motion import Motion

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
RNG = np.random.default_rng(0)
#: Focal length assumed for the PHALP clips (1080p phone video, ~65° horizontal FOV);
#: the stored convention (37500 px) is not metric in depth.
PHONE_FOCAL = 1500.0


def need(rel: str) -> Path:
    p = DATA / rel
    if not p.exists():
        pytest.skip(f"shared test data not found: {p} (needs ../shared/data next to the repo)")
    return p


def _rot_err(a, b):
    return (
        Rotation.from_rotvec(a.reshape(-1, 3)).inv() * Rotation.from_rotvec(b.reshape(-1, 3))
    ).magnitude()


def _motion(T=20, fps=30.0):
    poses = RNG.normal(scale=0.4, size=(T, 24, 3))
    pelvis = RNG.normal(size=(T, 3)) + [0, 0.9, 0]
    return Motion(poses=poses, pelvis=pelvis, fps=fps, betas=np.arange(10) * 0.1)


# ---------------------------------------------------------------------- real files
@pytest.mark.parametrize("clip", ["walk", "stair_up"])
def test_phalp_real_clip_levelled(clip):
    path = need(f"estimator/phalp_{clip}.pkl")
    assert formats.detect_format(path) == "phalp"
    tr = phalp.read_phalp_track(path, focal=PHONE_FOCAL)
    m = tr.motion
    assert m.n_frames == {"walk": 67, "stair_up": 116}[clip]
    assert tr.focal == PHONE_FOCAL and tr.image_size == (1080, 1920)
    assert m.confidence is not None and m.confidence.min() > 0.5
    fit = frontend.fit_floor(tr.sole_points, m.fps)
    lv = frontend.level_to_floor(m, fit)
    Q = frontend._rot_between(fit.normal, np.array([0.0, 1.0, 0.0]))
    kp = tr.keypoints @ Q.T - [0.0, fit.offset, 0.0]
    sole = kp[:, list(phalp.SOLE_KEYPOINTS)]
    J = fk(lv.poses, lv.pelvis)
    up = J[:, 12] - J[:, 0]
    up_y = up[:, 1] / np.linalg.norm(up, axis=1)
    low = sole[..., 1].min(1)
    d = lv.pelvis[-1] - lv.pelvis[0]
    speed = np.linalg.norm(d[[0, 2]]) / (m.n_frames - 1) * m.fps
    bones = np.linalg.norm(kp[:, [13, 10]] - kp[:, [14, 11]], axis=-1)  # knee-ankle (shank)
    print(
        f"\n{clip}: floor normal {fit.normal.round(3)} rms {fit.residual_rms * 100:.1f} cm, "
        f"low-foot std {low.std() * 100:.1f} cm, torso up_y {up_y.mean():.3f}, "
        f"pelvis above low foot {np.mean(lv.pelvis[:, 1] - low):.2f} m, speed {speed:.2f} m/s, "
        f"shank {bones.mean():.3f} +- {bones.std() * 1000:.1f} mm"
    )
    assert np.all(lv.pelvis[:, 1] > sole[..., 1].max(1))  # pelvis above the feet
    assert np.all(kp[:, 0, 1] > kp[:, 8, 1])  # nose above mid-hip
    assert up_y.mean() > (0.95 if clip == "walk" else 0.8)
    assert bones.std() < 0.01  # bone lengths steady over time
    if clip == "walk":
        assert low.std() < 0.05
        assert 0.5 < speed < 2.0


def test_phalp_focal_default_is_the_videos_diagonal():
    """Without a focal length the depth is read at the video's diagonal in pixels; the
    stored convention (a 37500 px lens) puts the walker 111 "m" away, and with it the
    estimator's depth noise: its pelvis jumps at tens of metres per second."""
    path = need("estimator/phalp_walk.pkl")
    tr = phalp.read_phalp_track(path)
    assert tr.focal == pytest.approx(np.hypot(1080, 1920))
    stored = phalp.read_phalp_track(path, focal="phalp")
    assert stored.focal == pytest.approx(5000 / 256 * 1920)
    assert 100 < -stored.motion.pelvis[:, 2].mean() < 120  # depth ~111 "m" in that convention
    assert 5 < -tr.motion.pelvis[:, 2].mean() < 8  # 111 * 2203 / 37500
    for other in (stored, phalp.read_phalp_track(path, focal=PHONE_FOCAL)):
        np.testing.assert_allclose(other.motion.pelvis[:, 0], tr.motion.pelvis[:, 0])
        np.testing.assert_allclose(other.motion.poses, tr.motion.poses)

    def top_speed(track: phalp.PhalpTrack) -> float:
        return float(np.linalg.norm(np.diff(track.motion.pelvis, axis=0), axis=1).max() * 30)

    assert top_speed(stored) > 50.0 > 8.0 > top_speed(tr)  # m/s (measured 81.8 and 5.1)
    with pytest.raises(InputError, match="expected 'diagonal', 'phalp', '4dhumans' or a focal"):
        phalp.read_phalp_track(path, focal="wide")


@pytest.mark.parametrize("clip,T", [("walk", 67), ("stair_up", 116)])
def test_labels_csv(clip, T):
    L = csv.read_contact_labels(need(f"estimator/phalp_{clip}_labels.csv"))
    assert L.shape == (T, 4)
    assert set(np.unique(L)) <= {0.0, 1.0}
    np.testing.assert_array_equal(L[:, 0], L[:, 1])
    assert L.mean() > 0.3  # feet touch most of the time while walking


def test_tum_orb_alignment():
    ts_gt, gt = trajectory.read_tum(need("camera/tum_fr1_xyz_groundtruth.txt"))
    ts_orb, orb = trajectory.read_tum(need("camera/tum_fr1_xyz_orb_mono.txt"))
    ia, ib = frontend.associate(ts_orb, ts_gt, max_dt=0.02)
    assert len(ia) >= 25
    est, ref = orb[ia], gt[ib]
    sim, aligned = frontend.align_trajectory(est, ref, n_frames=None)
    ate = frontend.ate_rmse(aligned, ref)
    sim2, aligned2 = frontend.align_trajectory(est, ref, n_frames=2)
    ate2 = frontend.ate_rmse(aligned2, ref)
    halves = [
        frontend.align_trajectory(est[s], ref[s], n_frames=None)[0].s
        for s in (slice(0, len(ia) // 2), slice(len(ia) // 2, None))
    ]
    print(
        f"\nTUM ORB: {len(ia)} pairs, scale {sim.s:.4f} (halves {halves[0]:.4f}, "
        f"{halves[1]:.4f}), ATE all-frames {ate * 100:.2f} cm, first-2 scale {sim2.s:.4f} "
        f"ATE {ate2 * 100:.1f} cm"
    )
    assert ate < 0.05
    assert abs(halves[0] - halves[1]) / sim.s < 0.15
    assert ate2 < 0.5


def test_cmu_bvh():
    path = need("motion/cmu_131_01_walk.bvh")
    assert formats.detect_format(path) == "bvh"
    m = formats.read(path)
    assert m.n_frames == 994 and m.fps == pytest.approx(120.0, rel=1e-5)  # 0.00833333 s
    J = m.joints
    bl = np.linalg.norm(J[:, 1:] - J[:, list(PARENTS[1:])], axis=-1)
    assert bl.std(0).max() < 0.01
    low = J[:, [7, 8, 10, 11], 1].min(1)
    assert low.std() < 0.03
    # Walking speed over 1 s windows: start, walk, stop.
    w = int(m.fps)
    v = np.linalg.norm(J[w:, 0, [0, 2]] - J[:-w, 0, [0, 2]], axis=1)
    assert 0.5 < v.max() < 2.0
    # SMPL rest offsets scaled to the BVH bone lengths + the retargeted poses
    # reproduce the BVH bone directions.
    off = rest_offsets().copy()
    off[1:] *= (np.median(bl, 0) / np.linalg.norm(off[1:], axis=1))[:, None]
    F = fk(m.poses, m.pelvis, off)
    d1 = F[:, 1:] - F[:, list(PARENTS[1:])]
    d2 = J[:, 1:] - J[:, list(PARENTS[1:])]
    cos = np.sum(d1 * d2, -1) / np.linalg.norm(d1, axis=-1) / np.linalg.norm(d2, axis=-1)
    ang = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    single = [j - 1 for j in range(1, 24) if PARENTS[j] not in (0, 9)]
    multi = [j - 1 for j in range(1, 24) if PARENTS[j] in (0, 9)]
    print(
        f"\nCMU: peak speed {v.max():.2f} m/s, low-foot std {low.std() * 100:.1f} cm, "
        f"bone dir error single-child max {ang[:, single].max():.2e} deg, "
        f"pelvis/spine3 children mean {ang[:, multi].mean():.1f} max {ang[:, multi].max():.1f} deg"
    )
    assert ang[:, single].max() < 1e-4
    assert ang[:, multi].mean() < 5.0


def test_aistpp():
    path = need("motion/aistpp_gWA_dance_smpl.pkl")
    assert formats.detect_format(path) == "aistpp"
    m = formats.read(path)
    assert m.n_frames == 720 and m.fps == 60.0
    J = fk(m.poses, m.pelvis)
    low = J[:, [7, 8, 10, 11], 1].min(1)
    assert 0.65 < np.median(low) < 0.8  # the floor near y = 0.71
    assert low.std() < 0.05


# ------------------------------------------------------------------ round trips
def test_bvh_round_trip(tmp_path):
    m = _motion()
    for upm, order in ((1.0, "ZYX"), (100.0, "XYZ")):
        p = bvh.write_bvh(tmp_path / f"m{upm:g}.bvh", m, units_per_metre=upm, order=order)
        back = formats.read(p)
        assert _rot_err(back.poses, m.poses).max() < 1e-6
        np.testing.assert_allclose(back.pelvis, m.pelvis, atol=1e-6)
        np.testing.assert_allclose(back.joints, fk(m.poses, m.pelvis), atol=1e-6)
        assert back.fps == pytest.approx(m.fps, rel=1e-8)
    # The frame rate comes back as written, to full precision: 30 fps was 30.00000003
    # with the 10-decimal Frame Time written before.
    for fps in (30.0, 29.97, 120.0):
        p = bvh.write_bvh(tmp_path / "rate.bvh", replace(m, fps=fps))
        assert formats.read(p).fps == pytest.approx(fps, rel=1e-14)


def test_bvh_keeps_the_skeleton_of_a_motion_with_joints(tmp_path):
    """A refined result of a tall subject written and read back: its joints, not the
    neutral SMPL's (202 mm apart on the CMU walker before the writer took them)."""
    import physdyn
    from physdyn import synthetic

    body = physdyn.Humanoid.from_height(1.95, mass=90.0)
    r = physdyn.refine(synthetic.walk(body, n_steps=2, fps=30.0), body=body, progress=False)
    motion = r.to_motion()
    back = formats.read(bvh.write_bvh(tmp_path / "tall.bvh", motion, units_per_metre=100.0))
    np.testing.assert_allclose(back.joints, r.joints, atol=1e-6)
    neutral = formats.read(bvh.write_bvh(tmp_path / "n.bvh", replace(motion, joints=None)))
    assert np.abs(neutral.joints - r.joints).max() > 0.05


def test_amass_round_trip_and_axes(tmp_path):
    m = _motion()
    m = Motion(
        poses=np.concatenate([m.poses[:, :22], np.zeros((20, 2, 3))], 1),
        pelvis=m.pelvis,
        fps=m.fps,
        betas=m.betas,
    )
    p = amass.write_amass(tmp_path / "a.npz", m, gender="female")
    z = np.load(p)
    assert z["poses"].shape == (20, 156) and float(z["mocap_framerate"]) == 30.0
    # z up in the file: the file's z is physdyn's y.
    np.testing.assert_allclose(z["trans"][:, 2] + amass.rest_pelvis()[2], m.pelvis[:, 1])
    assert formats.detect_format(p) == "amass"
    with pytest.warns(UserWarning, match="the 30 finger joints"):
        back = formats.read(p)
    assert _rot_err(back.poses, m.poses).max() < 1e-9
    np.testing.assert_allclose(back.pelvis, m.pelvis, atol=1e-12)
    np.testing.assert_allclose(back.betas[:10], m.betas)


def test_amass_z_up_known_case(tmp_path):
    # A standing person in a z-up file: root rotated +90° about x (SMPL y -> z).
    T = 3
    poses = np.zeros((T, 72))
    poses[:, :3] = [np.pi / 2, 0, 0]
    trans = np.tile([0.5, 1.0, 0.9], (T, 1))
    np.savez(
        tmp_path / "z.npz", poses=poses, trans=trans, mocap_frame_rate=120.0, betas=np.zeros(10)
    )
    m = formats.read(tmp_path / "z.npz")
    np.testing.assert_allclose(
        Rotation.from_rotvec(m.poses[:, 0]).as_matrix(), np.tile(np.eye(3), (T, 1, 1)), atol=1e-12
    )
    np.testing.assert_allclose(m.pelvis[0], amass.R_UP @ (trans[0] + amass.rest_pelvis()))
    assert m.pelvis[0, 1] == pytest.approx(0.9 + amass.rest_pelvis()[2])
    assert m.fps == 120.0


def test_npz_round_trip_and_write(tmp_path):
    m = _motion()
    p = formats.write(tmp_path / "m.npz", m)
    assert formats.detect_format(p) == "physdyn"
    back = formats.read(p)
    np.testing.assert_allclose(back.poses, m.poses)
    np.testing.assert_allclose(back.pelvis, m.pelvis)


def test_contacts_csv_round_trip(tmp_path):
    F = RNG.normal(size=(5, 4, 3))
    L = (RNG.random((5, 4)) > 0.5).astype(float)
    p = csv.write_contacts_csv(tmp_path / "c.csv", F, L, fps=60.0)
    head = p.read_text().splitlines()[0].split(",")
    assert head[:5] == ["frame", "time", "left_heel_fx", "left_heel_fy", "left_heel_fz"]
    np.testing.assert_array_equal(csv.read_contact_labels(p), L)


def test_tum_write_read_and_camera(tmp_path):
    c2w = np.tile(np.eye(4), (4, 1, 1))
    c2w[:, :3, :3] = Rotation.random(4, random_state=5).as_matrix()
    c2w[:, :3, 3] = RNG.normal(size=(4, 3))
    p = trajectory.write_tum(tmp_path / "t.txt", np.arange(4.0), c2w)
    _ts, back = trajectory.read_tum(p)
    np.testing.assert_allclose(back, c2w, atol=1e-8)
    w2c = trajectory.load_camera(p)
    np.testing.assert_allclose(w2c @ c2w, np.tile(np.eye(4), (4, 1, 1)), atol=1e-8)
    np.save(tmp_path / "e.npy", w2c)
    np.testing.assert_allclose(trajectory.load_camera(tmp_path / "e.npy"), w2c)


def _smooth_c2w(T, fps):
    """A camera-to-world trajectory, smooth in time: (T, 4, 4)."""
    t = np.arange(T) / fps
    P = np.tile(np.eye(4), (T, 1, 1))
    P[:, :3, :3] = Rotation.from_rotvec(np.stack([0.2 * t, 0.3 * np.sin(t), 0 * t], 1)).as_matrix()
    P[:, :3, 3] = np.stack([np.cos(t), 0.1 * t, np.sin(0.5 * t)], 1)
    return P


def test_key_frame_trajectory_resampled_by_timestamps(tmp_path):
    T, fps, every = 61, 30.0, 6
    c2w = _smooth_c2w(T, fps)
    keys = np.arange(0, T, every)
    # Seconds from the video's start: exact at the key frames, close between them.
    p = trajectory.write_tum(tmp_path / "kf.txt", keys / fps, c2w[keys])
    with pytest.warns(UserWarning, match="11 poses for 61 frames"):
        w2c = trajectory.load_camera(p, frames=T, fps=fps)
    got = frontend.invert_poses(w2c)
    np.testing.assert_allclose(got[keys], c2w[keys], atol=1e-8)
    assert np.abs(got[:, :3, 3] - c2w[:, :3, 3]).max() < 5e-3  # 0.2 s chords of a smooth path
    # Frame indices (whole numbers), and absolute timestamps with the video's start.
    q = trajectory.write_tum(tmp_path / "idx.txt", keys.astype(float), c2w[keys])
    with pytest.warns(UserWarning, match="up to 6 frames apart"):
        np.testing.assert_allclose(trajectory.load_camera(q, frames=T, fps=fps), w2c, atol=1e-3)
    t0 = 1305031102.175304
    r = trajectory.write_tum(tmp_path / "abs.txt", t0 + keys / fps, c2w[keys])
    with pytest.raises(InputError, match=r"counted from its first frame.*camera-start"):
        trajectory.load_camera(r, frames=T, fps=fps)
    with pytest.warns(UserWarning, match="poses for 61 frames"):
        np.testing.assert_allclose(
            trajectory.load_camera(r, frames=T, fps=fps, start=t0), w2c, atol=1e-3
        )
    # Frames the key frames do not cover hold the end poses, with a warning.
    late = trajectory.write_tum(tmp_path / "late.txt", keys[2:] / fps, c2w[keys[2:]])
    with pytest.warns(UserWarning, match="12 of 61 frames lie outside"), warnings.catch_warnings():
        warnings.filterwarnings("ignore", ".*9 poses for")
        held = frontend.invert_poses(trajectory.load_camera(late, frames=T, fps=fps))
    np.testing.assert_allclose(held[:12], np.broadcast_to(c2w[12], (12, 4, 4)), atol=1e-6)
    # Timestamps that go back are refused, naming the line (the file's header is line 1),
    # in a key-frame trajectory and in one read pose by pose alike.
    bad = trajectory.write_tum(tmp_path / "bad.txt", np.array([0.0, 0.1, 0.05]), c2w[:3])
    with pytest.raises(InputError, match=r"line 4: timestamp.*line 3 is at 0\.1"):
        trajectory.load_camera(bad, frames=T, fps=fps)
    back = np.arange(T) / fps
    back[5] = back[3]
    back_file = trajectory.write_tum(tmp_path / "back.txt", back, c2w)
    with pytest.raises(InputError, match="timestamps that increase"):
        trajectory.load_camera(back_file, frames=T, fps=fps)
    with pytest.raises(InputError, match="timestamp of pose 2"):  # arrays: by pose
        trajectory.resample_trajectory(np.array([0.0, 0.1, 0.05]), c2w[:3], T, fps)
    # One pose per frame is still read pose by pose, whatever its timestamps.
    same = trajectory.write_tum(tmp_path / "all.txt", t0 + np.arange(T) * 7.0, c2w)
    np.testing.assert_allclose(
        trajectory.load_camera(same, frames=T, fps=fps), frontend.invert_poses(c2w), atol=1e-8
    )


def _write_droid(folder: Path, frames: np.ndarray, c2w: np.ndarray) -> Path:
    """A DROID-SLAM reconstruction folder: world-to-camera tx ty tz qx qy qz qw poses."""
    folder.mkdir()
    w2c = frontend.invert_poses(c2w)
    q = Rotation.from_matrix(w2c[:, :3, :3]).as_quat()
    np.save(folder / "poses.npy", np.concatenate([w2c[:, :3, 3], q], axis=1).astype(np.float32))
    np.save(folder / "tstamps.npy", frames.astype(np.float32))
    return folder


def test_droid_reconstruction_folder_is_a_key_frame_trajectory(tmp_path):
    """``reconstructions/NAME`` (or a poses file in it) reads as the same key frames written
    as TUM text with frame indices, its indices counted in steps of DROID-SLAM's --stride;
    its mistakes are named, and a bare (N, 7) array is told where it belongs."""
    T, fps, every = 61, 30.0, 6
    c2w = _smooth_c2w(T, fps)
    keys = np.arange(0, T, every)
    tum = trajectory.write_tum(tmp_path / "idx.txt", keys.astype(float), c2w[keys])
    droid = _write_droid(tmp_path / "rec", keys, c2w[keys])
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", ".*11 poses for 61 frames")
        warnings.filterwarnings("ignore", ".*40 of 61 frames lie outside")  # the stride missed
        want = trajectory.load_camera(tum, frames=T, fps=fps)
        for camera in (droid, droid / "poses.npy"):
            got = trajectory.load_camera(camera, frames=T, fps=fps)
            np.testing.assert_allclose(got, want, atol=1e-5)  # float32 files
        # DROID-SLAM run with --stride 3: the same poses at frame indices keys / 3.
        strided = _write_droid(tmp_path / "s3", keys // 3, c2w[keys])  # 0, 2, ... 20
        with pytest.warns(UserWarning, match="camera_stride=3"):
            trajectory.load_camera(strided, frames=T, fps=fps)
        got = trajectory.load_camera(strided, frames=T, fps=fps, stride=3)
        np.testing.assert_allclose(got, want, atol=1e-5)
        # Another poses file in the folder is read as given, with the folder's tstamps.
        np.save(droid / "poses_fixed.npy", np.load(droid / "poses.npy"))
        np.testing.assert_allclose(
            trajectory.load_camera(droid / "poses_fixed.npy", frames=T, fps=fps), want, atol=1e-5
        )
    ts, back = trajectory.read_droid(droid)
    np.testing.assert_array_equal(ts, keys)
    np.testing.assert_allclose(back, c2w[keys], atol=1e-5)
    with pytest.raises(InputError, match="tstamps are frame indices"):
        trajectory.load_camera(droid, frames=T, fps=fps, start=0.0)
    with pytest.raises(InputError, match=r"field 'camera_stride'.*timestamps in seconds"):
        seconds = trajectory.write_tum(tmp_path / "s.txt", keys / fps, c2w[keys])
        trajectory.load_camera(seconds, frames=T, fps=fps, stride=3)
    poses = np.load(droid / "poses.npy")
    np.save(droid / "tstamps.npy", keys[:-1].astype(float))
    with pytest.raises(InputError, match=r"tstamps\.npy: field 'tstamps': expected \(11,\)"):
        trajectory.load_camera(droid, frames=T, fps=fps)
    for bad, field in ((keys + 0.5, "tstamps[0]"), (keys[::-1], "tstamps[1]")):
        np.save(droid / "tstamps.npy", bad.astype(float))
        with pytest.raises(InputError, match=re.escape(f"field '{field}': expected increasing")):
            trajectory.load_camera(droid, frames=T, fps=fps)
    np.save(droid / "tstamps.npy", keys.astype(float))
    bad = poses.copy()
    bad[3, 3:] *= 2.0
    np.save(droid / "poses.npy", bad)
    with pytest.raises(InputError, match=r"field 'poses\[3\]': expected 7 finite numbers") as e:
        trajectory.load_camera(droid, frames=T, fps=fps)
    assert "\n" not in str(e.value)
    with open(droid / "poses.npy", "wb") as f:  # a zip under the name
        np.savez(f, poses=poses)
    with pytest.raises(InputError, match=r"poses\.npy: field '\(file\)'.*found a zip archive"):
        trajectory.load_camera(droid / "poses.npy", frames=T, fps=fps)
    (tmp_path / "bare").mkdir()
    np.save(tmp_path / "bare" / "poses.npy", poses)
    with pytest.raises(InputError, match=r"\(11, 7\): rows of poses.*tstamps\.npy beside it"):
        trajectory.load_camera(tmp_path / "bare" / "poses.npy", frames=T, fps=fps)
    with pytest.raises(InputError, match=r"tstamps\.npy: field '\(file\)'.*DROID-SLAM"):
        trajectory.load_camera(tmp_path / "bare", frames=T, fps=fps)
    with pytest.raises(InputError, match="field 'camera_stride': expected no stride"):
        trajectory.load_camera(tmp_path / "bare" / "poses.npy", stride=2)


def test_orb_key_frames_resampled_against_ground_truth():
    """The real ORB-SLAM key frames (0.6 s apart) at 30 fps, against the camera's motion capture."""
    ts_gt, gt = trajectory.read_tum(need("camera/tum_fr1_xyz_groundtruth.txt"))
    ts_orb, orb = trajectory.read_tum(need("camera/tum_fr1_xyz_orb_mono.txt"))
    start, fps = float(ts_orb[0]), 30.0
    T = int((ts_orb[-1] - start) * fps) + 1
    with pytest.warns(UserWarning, match=f"{len(ts_orb)} poses for {T} frames"):
        est = trajectory.resample_trajectory(ts_orb, orb, T, fps, start)
    ref = trajectory.resample_trajectory(ts_gt, gt, T, fps, start)  # 100 Hz: denser than 30 fps
    ate = frontend.ate_rmse(frontend.align_trajectory(est, ref, n_frames=None)[1], ref)
    ia, ib = frontend.associate(ts_orb, ts_gt, max_dt=0.02)
    ate_keys = frontend.ate_rmse(
        frontend.align_trajectory(orb[ia], gt[ib], n_frames=None)[1], gt[ib]
    )
    print(f"\nORB key frames at {fps:g} fps: ATE {ate * 100:.1f} cm, {ate_keys * 100:.1f} at them")
    # Between key frames the hand-held camera's shake is lost: the error grows
    # from about 1 cm at the key frames to several cm, but stays a trajectory.
    assert ate_keys < 0.02 and ate_keys < ate < 0.15


# --------------------------------------------------------------- PHALP synthetic
def _phalp_records(T=6, gap=None):
    recs = {}
    for t in range(T):
        present = t != gap
        # Upright in OpenCV (180° about x), turning about the body's vertical.
        R = (
            Rotation.from_rotvec([np.pi, 0, 0]).as_matrix()
            @ Rotation.from_rotvec([0, 0.1 * t, 0]).as_matrix()
        )
        recs[f"img/{t:06d}.jpg"] = {
            "time": t,
            "tid": [1] if present else [],
            "conf": [0.9] if present else [],
            "size": [[1080, 1920]] if present else [],
            "camera": [np.array([0.1 * t, 0.2, 100.0])] if present else [],
            "3d_joints": [np.zeros((45, 3))] if present else [],
            "smpl": [
                {
                    "global_orient": R[None],
                    "body_pose": np.tile(np.eye(3), (23, 1, 1)),
                    "betas": np.zeros(10),
                }
            ]
            if present
            else [],
        }
    return recs


def test_phalp_synthetic_camera_and_focal(tmp_path):
    import joblib

    p = tmp_path / "track.pkl"
    joblib.dump(_phalp_records(), p)
    f_s = phalp.stored_focal((1080, 1920))
    tr = phalp.read_phalp_track(p, focal=f_s / 25.0, fps=25.0)
    m = tr.motion
    np.testing.assert_allclose(m.pelvis[:, 2], -(4.0 + amass.rest_pelvis()[2]))  # depth 100/25
    R0 = Rotation.from_rotvec(m.poses[:, 0]).as_matrix()
    assert np.all(R0[:, 1, 1] > 0.99)  # upright: the camera frame was turned y up
    assert m.fps == 25.0 and np.allclose(m.confidence, 0.9)
    # A moving camera: world-to-camera extrinsics translate the world.
    E = np.tile(np.eye(4), (6, 1, 1))
    E[:, :3, 3] = [0.0, 0.0, -1.0]
    m2 = formats.read(p, camera=E, world="y_up", focal="phalp")  # the stored depth, 100
    np.testing.assert_allclose(m2.pelvis[:, 2], 101.0 + amass.rest_pelvis()[2])
    with pytest.raises(InputError, match="extrinsics"):
        formats.read(p, camera=E[:4])
    # A TUM key-frame trajectory (frames 0, 2, 5 of 6 at 25 fps) is resampled at the
    # records: a camera moving at constant speed is recovered exactly.
    E[:, 2, 3] = -1.0 - 0.1 * np.arange(6)
    m2 = formats.read(p, camera=E, world="y_up")  # at the default focal, the diagonal
    keys = np.array([0, 2, 5])
    kf = trajectory.write_tum(tmp_path / "kf.txt", keys / 25.0, frontend.invert_poses(E[keys]))
    with pytest.warns(UserWarning, match="3 poses for 6 frames"):
        m3 = formats.read(p, camera=kf, world="y_up", fps=25.0)
    np.testing.assert_allclose(m3.pelvis, m2.pelvis, atol=1e-9)


def test_phalp_gaps_and_errors(tmp_path):
    import joblib

    p = tmp_path / "gap.pkl"
    joblib.dump(_phalp_records(gap=3), p)
    with pytest.raises(InputError, match="missing in 1 frames"):
        formats.read(p)
    tr = phalp.read_phalp_track(p, gaps="interpolate")
    assert tr.motion.n_frames == 6 and tr.filled.tolist() == [0, 0, 0, 1, 0, 0]
    np.testing.assert_allclose(tr.motion.pelvis[3, 0], 0.3 + amass.rest_pelvis()[0])
    with pytest.warns(UserWarning, match="uneven"):
        assert phalp.read_phalp(p, gaps="skip").n_frames == 5
    # No person anywhere.
    empty = {k: {**r, "tid": [], "smpl": [], "camera": []} for k, r in _phalp_records().items()}
    joblib.dump(empty, tmp_path / "empty.pkl")
    with pytest.raises(InputError, match="none with a person"):
        formats.read(tmp_path / "empty.pkl")
    # Truncated file.
    data = p.read_bytes()
    (tmp_path / "cut.pkl").write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match="truncated"):
        formats.read(tmp_path / "cut.pkl", format="phalp")
    with pytest.raises(InputError, match="track 7"):
        phalp.read_phalp(p, track=7, gaps="interpolate")


def test_read_unknown_and_bad(tmp_path):
    (tmp_path / "x.txt").write_text("hello")
    with pytest.raises(InputError):
        formats.read(tmp_path / "x.txt")
    with pytest.raises(InputError):
        formats.read(tmp_path / "missing.npz")
    np.savez(tmp_path / "k.npz", foo=np.zeros(3))
    with pytest.raises(InputError, match="keys"):
        formats.read(tmp_path / "k.npz")
    with open(tmp_path / "o.pkl", "wb") as fh:
        pickle.dump({"a": 1}, fh)
    with pytest.raises(InputError):
        formats.read(tmp_path / "o.pkl")
    with pytest.raises(InputError):
        formats.read(tmp_path / "x.txt", format="nope")
    np.savez(
        tmp_path / "len.npz", poses=np.zeros((5, 72)), trans=np.zeros((4, 3)), mocap_framerate=30.0
    )
    with pytest.raises(InputError, match="trans"):
        formats.read(tmp_path / "len.npz")
    # An option the format's reader does not take is an input error, not a TypeError.
    _motion().save(tmp_path / "m.npz")
    with pytest.raises(InputError, match=r"'fps'.*physdyn reader \(none\)"):
        formats.read(tmp_path / "m.npz", fps=30.0)


def test_movicam_folder(tmp_path):
    m = _motion(T=8)
    m = Motion(poses=m.poses, pelvis=m.pelvis, fps=30.0)
    J = fk(m.poses, m.pelvis)
    d = tmp_path / "seq"
    d.mkdir()
    np.save(d / "cam_ext.npy", np.tile(np.eye(4), (8, 1, 1)))
    np.save(d / "pred_con_gt.npy", (RNG.random((8, 4)) > 0.5).astype(float))
    np.save(d / "3d_joints.npy", J)
    assert formats.detect_format(d) == "movicam"
    got = formats.read(d)
    assert got.contacts.shape == (8, 4)
    # Poses from joints alone reproduce the joint positions (bone directions exact
    # except at the pelvis / spine3 Kabsch fits, which are exact on SMPL geometry).
    np.testing.assert_allclose(fk(got.poses, got.pelvis), J, atol=1e-9)
    np.save(d / "pred_con_gt.npy", np.zeros((7, 4)))
    with pytest.raises(InputError, match="pred_con_gt"):
        formats.read(d)


def test_which_inputs_are_per_frame_estimates(tmp_path):
    """`physdyn refine --smooth auto` smooths a PHALP pickle, alone or in a MoviCam
    folder (the folder's motion source decides), and nothing else."""
    from physdyn.formats.movicam import motion_source

    d = tmp_path / "seq"
    d.mkdir()
    np.save(d / "cam_ext.npy", np.tile(np.eye(4), (8, 1, 1)))
    assert motion_source(d) == ("joints", None) and not formats.is_estimate(d, "movicam")
    (d / "track.pkl").write_bytes(b"")
    assert motion_source(d) == ("pkl", d / "track.pkl") and formats.is_estimate(d, "movicam")
    _motion(T=8).save(d / "refined.npz")  # a motion file wins over the pickle
    assert motion_source(d)[0] == "npz" and not formats.is_estimate(d, "movicam")
    assert formats.is_estimate(tmp_path / "x.pkl", "phalp")
    assert not any(formats.is_estimate(tmp_path / "x", f) for f in ("bvh", "amass", "physdyn"))


def test_writers_are_atomic(tmp_path):
    m = _motion()
    target = tmp_path / "keep.bvh"
    target.write_text("old")
    bad = Motion(poses=m.poses, pelvis=m.pelvis, fps=m.fps)
    with pytest.raises(InputError), warnings.catch_warnings():
        bvh.write_bvh(target, bad, order="QQQ")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["keep.bvh"]


# ------------------------------------------------------------ bad input, one error
@pytest.mark.parametrize(
    ("text", "field", "expected", "found"),
    [
        ("", "(header)", "a header line with left_touch", "an empty file"),
        ("left_touch,right_touch\n", "(rows)", "one label row per frame", "only the header"),
        ("1,0\n0,1\n", "line 1 (header)", "a header line", "numbers '1,0' (no header line)"),
        ("x,left_touch\n1,1\n", "line 1 (header)", "a header line", "no right_touch column"),
        ("a,left_touch,right_touch\n0,1,1\n0,1\n", "line 3", "3 fields", "2 fields"),
        ("a,left_touch,right_touch\n0,1,1\n0,1,1,1\n", "line 3", "3 fields", "4 fields"),
        ("left_touch,right_touch\n\n1,0\n,1\n", "line 4: left_touch", "a number in [0, 1]", "''"),
        ("left_touch,right_touch\n1,1.7\n", "line 2: right_touch", "a number in [0, 1]", "'1.7'"),
        ("left_touch,right_touch\nnan,1\n", "line 2: left_touch", "a number in [0, 1]", "'nan'"),
    ],
)
def test_labels_csv_errors_name_the_line(tmp_path, text, field, expected, found):
    p = tmp_path / "lab.csv"
    p.write_text(text)
    with pytest.raises(InputError) as info:
        csv.read_contact_labels(p)
    e = info.value
    assert (e.source, e.field) == (str(p), field)
    assert expected in e.expected and found in e.found


def test_labels_csv_skips_blank_lines_and_reads_crlf(tmp_path):
    p = tmp_path / "lab.csv"
    p.write_bytes(b"i,left_touch,right_touch\r\n0,1,0\r\n\r\n1,0,1\r\n")
    np.testing.assert_array_equal(csv.read_contact_labels(p), [[1, 1, 0, 0], [0, 0, 1, 1]])


def test_camera_files_are_checked_per_pose(tmp_path):
    E = np.tile(np.eye(4), (3, 1, 1))
    E[1, :3, :3] = 0.0  # singular: scipy would stop on "Non-positive determinant"
    np.save(tmp_path / "e.npy", E)
    with pytest.raises(InputError) as info:
        trajectory.load_camera(tmp_path / "e.npy")
    assert (info.value.source, info.value.field) == (str(tmp_path / "e.npy"), "extrinsics[1]")
    assert "det 0" in info.value.found and "orthonormal" in info.value.expected
    E[1, :3, :3] = np.diag([1.0, 1.0, -1.0])  # a reflection
    with pytest.raises(InputError, match=r"extrinsics\[1\].*det -1"):
        trajectory.load_camera(E)
    E[1, :3, :3] = np.eye(3)
    E[2, 0, 3] = np.nan
    with pytest.raises(InputError, match=r"extrinsics\[2\]': expected finite values"):
        trajectory.load_camera(E)
    (tmp_path / "t.npy").write_text("not an array")
    with pytest.raises(InputError, match="found a text file starting 'not an array'"):
        trajectory.load_camera(tmp_path / "t.npy")
    ok = "1 0 0 0 0 0 0 1\n"
    for row, field, found in [
        ("2 0 nan 0 0 0 0 1", "line 2", "'2 0 nan 0 0 0 0 1'"),
        ("2 0 0 0 0 0 0 5", "line 2: qx qy qz qw", "norm 5"),
        ("2 0 0 0 0 0 0 0", "line 2: qx qy qz qw", "norm 0"),
    ]:
        p = tmp_path / "cam.txt"
        p.write_text(ok + row + "\n")
        with pytest.raises(InputError) as info:
            trajectory.load_camera(p)
        assert (info.value.source, info.value.field, info.value.found) == (str(p), field, found)


def test_scale_options_must_be_positive(tmp_path):
    p = bvh.write_bvh(tmp_path / "m.bvh", _motion(T=3))
    for bad in (0, -1, float("nan"), "cm"):
        with pytest.raises(InputError) as info:
            formats.read(p, scale=bad)
        assert (info.value.source, info.value.field) == (str(p), "scale")
        assert "positive" in info.value.expected
    with pytest.raises(InputError, match="units_per_metre"):
        bvh.write_bvh(tmp_path / "n.bvh", _motion(T=3), units_per_metre=0)
    for bad in (0.0, -2.0, np.inf):
        a = tmp_path / "a.pkl"
        with open(a, "wb") as fh:
            pickle.dump(
                {
                    "smpl_poses": np.zeros((3, 72)),
                    "smpl_trans": np.zeros((3, 3)),
                    "smpl_scaling": [bad],
                },
                fh,
            )
        with pytest.raises(InputError) as info:
            formats.read(a)
        assert (info.value.source, info.value.field) == (str(a), "smpl_scaling")


def test_npz_detection_says_what_the_file_is(tmp_path):
    p = _motion().save(tmp_path / "m.npz")
    (tmp_path / "cut.npz").write_bytes(p.read_bytes()[:200])
    with pytest.raises(InputError) as info:
        formats.read(tmp_path / "cut.npz")
    assert (info.value.expected, info.value.found) == (
        "a .npz archive",
        "a truncated or corrupt zip file",
    )
    (tmp_path / "t.npz").write_text("hello world\n")
    with pytest.raises(InputError, match="unrecognised content: a text file starting 'hello"):
        formats.read(tmp_path / "t.npz")


# ----------------------------------------- NaN in a source frame: a missing frame
def test_bvh_nan_frame_is_missing(tmp_path):
    m = _motion(T=5)
    lines = bvh.write_bvh(tmp_path / "m.bvh", m).read_text().splitlines()
    row = next(i for i, s in enumerate(lines) if s.startswith("Frame Time:")) + 3  # frame 2
    vals = lines[row].split()
    lines[row] = " ".join([*vals[:4], "nan", *vals[5:]])
    (tmp_path / "nan.bvh").write_text("\n".join(lines) + "\n")
    with pytest.warns(UserWarning, match=r"NaN/inf in 1 of 5 MOTION frames \(first: frame 2\)"):
        got = formats.read(tmp_path / "nan.bvh")
    assert got.missing.tolist() == [False, False, True, False, False]
    assert np.isnan(got.joints[2]).all()
    keep = ~got.missing
    assert _rot_err(got.poses[keep], m.poses[keep]).max() < 1e-6


def test_cmu_bvh_nan_frame_is_missing(tmp_path):
    text = need("motion/cmu_131_01_walk.bvh").read_text()
    head, motion = text.split("MOTION")
    rows = motion.strip().splitlines()
    frames = rows[2:8]
    frames[3] = " ".join(["nan", *frames[3].split()[1:]])
    cut = "\n".join([head + "MOTION", "Frames: 6", rows[1], *frames]) + "\n"
    (tmp_path / "cmu.bvh").write_text(cut)
    with pytest.warns(UserWarning, match="read as missing frames"):
        got = formats.read(tmp_path / "cmu.bvh")  # was LinAlgError: SVD did not converge
    assert got.missing.tolist() == [False, False, False, True, False, False]
    assert np.isfinite(got.poses[~got.missing]).all()


def test_phalp_nan_record_is_missing(tmp_path):
    import joblib

    recs = _phalp_records()
    list(recs.values())[2]["smpl"][0]["body_pose"][4] = np.nan
    joblib.dump(recs, tmp_path / "nan.pkl")
    with pytest.warns(UserWarning, match="img/000002.jpg"):
        m = formats.read(tmp_path / "nan.pkl")  # was LinAlgError in Motion
    assert m.missing.tolist() == [False, False, True, False, False, False]
    assert m.confidence[2] == 0.0 and np.isnan(m.pelvis[2]).all()
    # A gap next to the lost frame has nothing to blend from: missing too.
    recs = _phalp_records(gap=3)
    list(recs.values())[2]["camera"][0][:] = np.nan
    joblib.dump(recs, tmp_path / "gap.pkl")
    with pytest.warns(UserWarning, match="missing frames"):
        m = phalp.read_phalp(tmp_path / "gap.pkl", gaps="interpolate")
    assert m.missing.tolist() == [False, False, True, True, False, False]


def test_movicam_nan_joints_are_missing(tmp_path):
    m = _motion(T=6)
    J = fk(m.poses, m.pelvis)
    J[3, 7, 1] = np.nan
    d = tmp_path / "seq"
    d.mkdir()
    np.save(d / "cam_ext.npy", np.tile(np.eye(4), (6, 1, 1)))
    np.save(d / "3d_joints.npy", J)
    with pytest.warns(UserWarning, match=r"3d_joints.npy: NaN/inf in 1 of 6 frames"):
        got = formats.read(d)  # was LinAlgError: SVD did not converge
    assert got.missing.tolist() == [False, False, False, True, False, False]
    keep = ~got.missing
    np.testing.assert_allclose(fk(got.poses, got.pelvis)[keep], J[keep], atol=1e-9)
    (d / "3d_joints.npy").write_text("junk")
    with pytest.raises(InputError, match=r"3d_joints.npy: field 'joints'.*a text file"):
        formats.read(d)


def test_load_npz_says_what_a_non_npz_file_is(tmp_path):
    from physdyn.io import load_npz

    np.save(tmp_path / "a.npy", np.zeros(3))
    with open(tmp_path / "p.pkl", "wb") as fh:
        pickle.dump({"a": 1}, fh)
    import joblib

    joblib.dump({"a": 1}, tmp_path / "z.pkl", compress=3)  # as PHALP writes its tracks
    bvh.write_bvh(tmp_path / "m.bvh", _motion(T=2))
    (tmp_path / "x.txt").write_text("x marks the spot")  # 'x' starts a zlib header too
    refine = "? `physdyn refine` reads those)"
    for name, found in [
        ("a.npy", "a single .npy array"),
        ("p.pkl", f"a pickle (an AIST++ motion or a 4D-Humans/PHALP track{refine}"),
        (
            "z.pkl",
            f"a zlib-compressed file (a 4D-Humans/PHALP track, as joblib writes them{refine}",
        ),
        ("m.bvh", "a BVH motion capture file"),
        ("x.txt", "a text file starting 'x marks the spot'"),
        ("none.npz", "no such file"),
    ]:
        with pytest.raises(InputError) as info:
            load_npz(tmp_path / name, "a physdyn result .npz")
        assert str(info.value) == (
            f"{tmp_path / name}: field '(file)': expected a physdyn result .npz, found {found}"
        )
    np.savez(tmp_path / "ok.npz", q=np.ones(2))
    assert load_npz(tmp_path / "ok.npz")["q"].tolist() == [1.0, 1.0]


def test_load_npy_says_what_a_file_is_and_refuses_text_arrays(tmp_path):
    from physdyn.io import load_npy

    np.save(tmp_path / "ok.npy", np.arange(3))
    assert load_npy(tmp_path / "ok.npy").tolist() == [0, 1, 2]
    np.save(tmp_path / "words.npy", np.array(["a", "b"]))
    (tmp_path / "text.npy").write_text("1,2,3")
    for name, found in [
        ("words.npy", "<U1 values"),
        ("text.npy", "a text file starting '1,2,3'"),
        ("none.npy", "no such file"),
    ]:
        with pytest.raises(InputError) as info:
            load_npy(tmp_path / name, "a (T, 4) .npy array", "labels")
        assert str(info.value) == (
            f"{tmp_path / name}: field 'labels': expected a (T, 4) .npy array, found {found}"
        )


def test_phalp_source_says_which_track_and_records(tmp_path):
    import joblib
    from conftest import shared_file

    records = phalp.load_records(shared_file("estimator/phalp_walk.pkl"))
    whole = formats.read(shared_file("estimator/phalp_walk.pkl"), focal=1500)
    assert whole.source == str(shared_file("estimator/phalp_walk.pkl"))
    for _, rec in records[:3]:
        rec["tid"] = []  # the person appears in record 3
    late = tmp_path / "late.pkl"
    joblib.dump(dict(records), late)
    m = formats.read(late, focal=1500)
    assert m.n_frames == 64 and m.source == f"{late} (track 1 of [1], records 3-66 of 67)"


def test_a_pickle_of_a_few_bytes_is_a_corrupt_file(tmp_path):
    bad = tmp_path / "x.pkl"
    bad.write_bytes(b"\x80\x04junk")  # a pickle's header, then nothing it can read
    with pytest.raises(InputError, match="a truncated or corrupt file"):
        phalp.read_phalp(bad)
    bad.write_bytes(b"junk")  # not a pickle at all: the error says what it is
    with pytest.raises(InputError, match="found a text file starting 'junk'"):
        phalp.read_phalp(bad)


def _edit_record(recs: dict, k: int, **fields) -> dict:
    key = list(recs)[k]
    return {**recs, key: {**recs[key], **fields}}


@pytest.mark.parametrize(
    ("edit", "field", "found"),
    [
        ({"smpl": [None]}, "smpl", "None"),
        ({"smpl": [{"global_orient": np.eye(3)[None]}]}, "smpl", "keys ['global_orient']"),
        (
            {"smpl": [{"global_orient": np.zeros((1, 3)), "body_pose": np.zeros((23, 3, 3))}]},
            "smpl.global_orient",
            "shape (1, 3)",
        ),
        ({"3d_joints": [np.zeros((44, 3))]}, "3d_joints", "shape (44, 3)"),
        ({"conf": []}, "conf", "missing"),
        ({"size": [["a", "b"]]}, "size", "text 'a'"),
        ({"size": [[0, 0]]}, "size", "[0. 0.]"),
        ({"tid": 1}, "tid", "1"),
        ({"time": "x"}, "time", "text 'x'"),
        ({"camera": [np.array([0.1, 0.2, -3.0])]}, "camera", "-3"),
    ],
)
def test_a_malformed_phalp_record_is_named(tmp_path, edit, field, found):
    """One bad record of a PHALP pickle: one error naming the record and its field, not
    the traceback of the conversion that meets it."""
    import joblib

    recs = _edit_record(_phalp_records(), 0 if field in ("size", "tid") else 2, **edit)
    joblib.dump(recs, tmp_path / "bad.pkl")
    with pytest.raises(InputError) as err:
        phalp.read_phalp(tmp_path / "bad.pkl")
    key = list(recs)[0 if field in ("size", "tid") else 2]
    assert err.value.field == f"{key}: {field}" and found in err.value.found, str(err.value)
    # Betas of another length than the track's first record's.
    smpl = dict(_phalp_records()[key]["smpl"][0], betas=np.zeros(3))
    joblib.dump(_edit_record(_phalp_records(), 2, smpl=[smpl]), tmp_path / "b.pkl")
    with pytest.raises(InputError, match="10 shape numbers, as in the track's first record"):
        phalp.read_phalp(tmp_path / "b.pkl")


def test_malformed_bvh_and_amass_files_are_named(tmp_path):
    text = bvh.write_bvh(tmp_path / "m.bvh", _motion(T=5)).read_text()
    head, motion = text.split("MOTION")
    cases = {
        "channel": (text.replace("Zrotation", "Wrotation", 1), "(hierarchy)", "'Wrotation'"),
        "offset": (
            head.replace("OFFSET", "OFFSET nan nan nan #", 1) + "MOTION" + motion,
            "(hierarchy)",
            "OFFSET nan",
        ),
        "cut": (head, "(hierarchy)", "no MOTION section"),
        "text": (text.rstrip() + " abc\n", "MOTION", "'abc' in frame 5"),
    }
    for name, (content, field, found) in cases.items():
        (tmp_path / f"{name}.bvh").write_text(content)
        with pytest.raises(InputError) as err:
            formats.read(tmp_path / f"{name}.bvh")
        assert err.value.field == field and found in err.value.found, (name, str(err.value))
    m = _motion()
    poses = np.concatenate([m.poses, np.zeros((len(m.poses), 28, 3))], 1)  # (T, 52, 3): SMPL-H
    base = {"poses": poses, "trans": m.pelvis, "mocap_framerate": 30.0}
    np.savez(tmp_path / "ok.npz", **base)
    with pytest.warns(UserWarning, match="SMPL-H"):
        assert formats.read(tmp_path / "ok.npz").n_frames == len(m.poses)
    for name, extra, field in (
        ("fps", {"mocap_framerate": "x"}, "fps"),
        ("betas", {"betas": ["a"]}, "betas"),
    ):
        np.savez(tmp_path / f"{name}.npz", **{**base, **extra})
        with pytest.raises(InputError) as err, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            formats.read(tmp_path / f"{name}.npz")
        assert err.value.field == field and "text" in err.value.found, str(err.value)


def test_extrinsics_must_be_rigid_transforms():
    E = np.tile(np.eye(4), (6, 1, 1))
    E[5, 3] = [1.0, 2.0, 3.0, 4.0]
    with pytest.raises(InputError, match=r"extrinsics\[5\]': expected a last row \[0, 0, 0, 1\]"):
        trajectory.load_camera(E)


def _walk_seen_by(camera_c2w: np.ndarray, fps: float = 30.0) -> tuple[dict, Motion]:
    """PHALP records of a synthetic walk seen by a moving camera (y-up world, metric)."""
    import physdyn
    from physdyn import synthetic

    gt = synthetic.walk(physdyn.Humanoid.default(), n_steps=10, fps=fps)
    R, c = camera_c2w[:, :3, :3], camera_c2w[:, :3, 3]
    Rw = Rotation.from_rotvec(gt.poses[:, 0]).as_matrix()
    local = Rotation.from_rotvec(gt.poses[:, 1:].reshape(-1, 3)).as_matrix()
    local = local.reshape(gt.n_frames, 23, 3, 3)
    recs = {}
    for t in range(gt.n_frames):
        pelvis_c = R[t].T @ (gt.pelvis[t] - c[t])
        recs[f"img/{t:06d}.jpg"] = {
            "time": t,
            "tid": [1],
            "conf": [0.9],
            "size": [[1080, 1920]],
            "camera": [pelvis_c - amass.rest_pelvis()],
            "3d_joints": [np.zeros((45, 3))],
            "smpl": [
                {
                    "global_orient": (R[t].T @ Rw[t])[None],
                    "body_pose": local[t],
                    "betas": np.zeros(10),
                }
            ],
        }
    return recs, gt


def test_monocular_camera_scale_from_the_planted_feet(tmp_path, capsys):
    """A walk seen through the real TUM fr1_xyz hand-held camera (placed 3.5 m away),
    given as a monocular SLAM would (translation in units of 0.4 m): camera_scale="auto"
    finds 0.4 m per unit from the planted feet and puts the walk back where it was; the
    unscaled camera gets a warning that names the scale; a static camera has none to find.
    On the feet alone (frontend.camera_scale), 1 cm of white noise moves it by < 10 %,
    3 cm by < 15 % (measured over 10 draws: 7 % and 11 % at most)."""
    import joblib

    ts, c2w = trajectory.read_tum(need("camera/tum_fr1_xyz_groundtruth.txt"))
    fps = 30.0
    cam = trajectory.resample_trajectory(ts, c2w, 300, fps, float(ts[0]))
    cam[:, :3, :3] = np.eye(3)  # y up: the TUM orientations say nothing about this world
    cam[:, :3, 3] += [1.0, 1.2, -3.5] - cam[0, :3, 3]
    recs, gt = _walk_seen_by(cam, fps)  # 148 frames
    T = gt.n_frames
    cam = cam[:T]
    p = tmp_path / "walk.pkl"
    joblib.dump(recs, p)
    slam = cam.copy()
    slam[:, :3, 3] = (cam[:, :3, 3] - cam[0, :3, 3]) / 0.4 + [2.0, -1.0, 0.5]
    E = frontend.invert_poses(slam)
    # _walk_seen_by's depths are metric at the stored focal length (--focal phalp).
    track = phalp.read_phalp_track(p, camera=E, world="y_up", focal="phalp", camera_scale="auto")
    assert track.camera_scale == pytest.approx(0.4, rel=0.02)
    shift = track.motion.pelvis - gt.pelvis
    assert np.abs(shift - shift[0]).max() < 0.02  # the walk, moved as a whole
    with pytest.warns(UserWarning, match=r"scaled by 0\.4"):
        phalp.read_phalp_track(p, camera=E, world="y_up", focal="phalp")
    from physdyn.cli import main

    tum = trajectory.write_tum(tmp_path / "slam.txt", np.arange(T, dtype=float), slam)
    argv = ["refine", str(p), "--camera", str(tum), "--world", "y_up", "--focal", "phalp"]
    argv += ["--scene", "floor"]
    assert main([*argv, "--camera-scale", "auto", "-o", str(tmp_path / "r.npz")]) == 0
    out = capsys.readouterr().out
    assert re.search(r"camera: 0\.4\d* m per unit of .*slam\.txt's translation", out), out
    static = np.tile(np.eye(4), (T, 1, 1))
    with pytest.raises(InputError, match=r"field 'camera_scale'.*no motion"):
        phalp.read_phalp_track(p, camera=static, world="y_up", camera_scale="auto")
    # The estimator alone: its feet in the camera frame with centimetres of noise.
    feet_c = np.einsum("tji,tkj->tki", cam[:, :3, :3], gt.joints[:, [10, 11]] - cam[:, None, :3, 3])
    for noise, rel in ((0.01, 0.10), (0.03, 0.15)):
        noisy = feet_c + np.random.default_rng(1).normal(0.0, noise, feet_c.shape)
        for units in (0.4, 7.0):
            slam[:, :3, 3] = (cam[:, :3, 3] - cam[0, :3, 3]) / units
            s, contrast = frontend.camera_scale(noisy, slam, fps)
            assert s == pytest.approx(units, rel=rel) and contrast > 1.2
