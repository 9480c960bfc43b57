"""Bad input across the commands: one error line naming the file and field, exit code 2,
no traceback and nothing written (the cases a read-only audit of the CLI found)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import physdyn
from physdyn import synthetic
from physdyn.cli import main
from physdyn.errors import InputError
from physdyn.refinement import REFERENCE_FILLED


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """A short synthetic walk, its refinement, and the archives of both."""
    root = tmp_path_factory.mktemp("bad_input")
    body = physdyn.Humanoid.default()
    motion = synthetic.walk(body, n_steps=2, fps=60.0).slice(0, 40)
    result = physdyn.refine(motion, body=body, progress=False)
    return {
        "root": root,
        "motion": motion.save(root / "motion.npz"),
        "result": result.save(root / "result.npz"),
    }


def _broken(files: dict[str, Path], name: str, **changes: object) -> Path:
    """A copy of the result file with some keys replaced."""
    data = dict(np.load(files["result"], allow_pickle=False))
    data.update({k: np.asarray(v) for k, v in changes.items()})
    path = files["root"] / name
    np.savez(path, **data)
    return path


def _fails(capsys, argv: list[str], *said: str) -> str:
    """Run the command: exit 2, no traceback, and one error line, the last, holding each of
    ``said`` (notes on what was read may come before it)."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in err if ": error: " in line]
    assert len(errors) == 1 and err[-1] == errors[0], err
    assert err[-1].startswith(f"physdyn {argv[0]}: error: ") and "Traceback" not in err
    for text in said:
        assert text in err[-1], err[-1]
    return err[-1]


@pytest.mark.parametrize(
    "key,value,found",
    [
        ("mass", "x", "text 'x'"),
        ("mass", [70.0, 71.0], "shape (2,)"),
        ("mass", 3.0, "found 3"),
        ("body_scale", "x", "text 'x'"),
        ("fps", "x", "text 'x'"),
        ("status", ["ok"] * 38, "text 'ok'"),
        ("status", np.full(38, np.nan), "float64 values"),
        ("timings", "{bad", "text '{bad'"),
        ("config", 3.0, "found float 3.0"),
    ],
)
def test_a_result_with_a_broken_field_is_refused_by_eval_and_view(
    files, capsys, key, value, found
) -> None:
    """Text, several numbers or an implausible value where a result file keeps one number
    (or JSON) used to end in a traceback (exit 1) in `view` or `eval`."""
    bad = _broken(files, f"bad_{key}_{found[:4]}.npz", **{key: value})
    out = files["root"] / f"v_{key}.html"
    argv = {
        "view": ["view", str(bad), "-o", str(out)],
        "eval": ["eval", str(bad), str(files["motion"]), "--physics"],
    }
    for command in ("view", "eval") if key != "status" else ("view",):
        if command == "view" and key in ("fps", "timings", "config"):
            continue  # view reads neither the timings nor the config
        _fails(capsys, argv[command], bad.name, f"field '{key if key != 'config' else '(json)'}'")
        assert not out.exists()


def test_a_view_of_a_result_with_the_wrong_torques_writes_nothing(files, capsys) -> None:
    """The torques are checked with the rest of the file, before the page is written (the
    page and two plots used to be left behind when the third plot found them wrong)."""
    T = len(np.load(files["result"])["q"])
    bad = _broken(files, "short_tau.npz", tau=np.zeros((T, 5)))
    out, plots = files["root"] / "t.html", files["root"] / "t_plots"
    argv = ["view", str(bad), "-o", str(out), "--plots", str(plots)]
    _fails(capsys, argv, "short_tau.npz", "field 'tau'", f"({T}, 75)", f"found ({T}, 5)")
    assert not out.exists() and not plots.exists()


def test_a_config_file_that_is_not_an_object_is_refused(files, tmp_path, capsys) -> None:
    for name, text, found in (("n.json", "3", "int 3"), ("z.json", "null", "null")):
        cfg = tmp_path / name
        cfg.write_text(text)
        out = tmp_path / "r.npz"
        argv = ["refine", str(files["motion"]), "--config", str(cfg), "-o", str(out)]
        _fails(capsys, argv, name, "an object of Config fields", found)
        assert not out.exists()


def test_an_output_that_is_an_input_is_refused(files, tmp_path, capsys) -> None:
    copy = tmp_path / "same.npz"
    copy.write_bytes(files["motion"].read_bytes())
    before = copy.read_bytes()
    _fails(capsys, ["refine", str(copy), "-o", str(copy)], "a file other than the inputs")
    assert copy.read_bytes() == before


def test_usage_errors_are_one_line(capsys) -> None:
    """argparse's own errors (a bad option value, a missing argument) used to come after
    its 14-line usage block."""
    _fails(capsys, ["refine", "x.npz", "--mass", "-5", "-o", "r.npz"], "--mass", "--help")
    _fails(capsys, ["refine"], "required", "physdyn refine --help")


def test_outputs_in_the_way_fail_before_the_work(files, tmp_path, capsys) -> None:
    """A folder where one of several outputs goes: the demo fails before it refines (it
    used to leave its first three files and exit 1 on a temporary file's name), and a
    plot fails with the plot's name."""
    (tmp_path / "demo" / "viewer.html").mkdir(parents=True)
    _fails(
        capsys, ["demo", "--steps", "2", "-o", str(tmp_path / "demo")], "viewer.html", "a folder"
    )
    assert sorted(p.name for p in (tmp_path / "demo").iterdir()) == ["viewer.html"]
    plots = tmp_path / "plots"
    (plots / "foot_sliding.png").mkdir(parents=True)
    argv = ["eval", str(files["result"]), str(files["motion"]), "--plots", str(plots)]
    _fails(capsys, argv, "foot_sliding.png", "a file path to write", "a folder")


def test_a_bvh_whose_braces_do_not_balance_is_refused(tmp_path) -> None:
    """Every '}' removed used to read as a wrong skeleton (poses 1.6 rad off), and an extra
    one was reported as 'no MOTION section'."""
    from physdyn.errors import InputError

    body = physdyn.Humanoid.default()
    motion = synthetic.walk(body, n_steps=2, fps=60.0).slice(0, 5)
    good = physdyn.formats.write(tmp_path / "good.bvh", motion)
    text = good.read_text()
    head, tail = text.split("MOTION", 1)
    cases = {
        "open.bvh": (
            "\n".join(line for line in head.splitlines() if line.strip() != "}"),
            "not closed",
        ),
        "extra.bvh": (head + "}\n", "a '}' that closes no '{'"),
    }
    for name, (hierarchy, said) in cases.items():
        path = tmp_path / name
        path.write_text(hierarchy + "\nMOTION" + tail)
        with pytest.raises(InputError, match=said):
            physdyn.formats.read(path)
    assert physdyn.formats.read(good).n_frames == 5


@pytest.mark.filterwarnings("ignore:.*were reset")  # a camera-frame track on y = 0
def test_interpolated_gaps_are_flagged(tmp_path) -> None:
    """A PHALP gap read with gaps="interpolate" (confidence 0) is refined through and
    flagged REFERENCE_FILLED, as a NaN frame is."""
    import joblib
    from test_formats import _phalp_records

    path = tmp_path / "gap.pkl"
    joblib.dump(_phalp_records(T=8, gap=3), path)
    motion = physdyn.formats.read(path, gaps="interpolate", focal="phalp")
    assert motion.confidence[3] == 0.0
    result = physdyn.refine(motion, scene="flat", progress=False)
    flagged = np.flatnonzero(result.status & REFERENCE_FILLED)
    np.testing.assert_array_equal(flagged, [3])


def test_eval_says_a_motion_with_missing_frames_is_incomplete(files, tmp_path, capsys) -> None:
    motion = physdyn.Motion.load(files["motion"])
    poses = motion.poses.copy()
    poses[5:8] = np.nan
    holey = physdyn.Motion(poses=poses, pelvis=motion.pelvis, fps=motion.fps)
    path = holey.save(tmp_path / "holey.npz")
    _fails(capsys, ["eval", str(path), str(files["motion"])], f"3 of {motion.n_frames} frames")
    # The viewer draws it, filled as refine fills it.
    out = tmp_path / "v.html"
    assert main(["view", str(files["result"]), "--gt", str(path), "-o", str(out)]) == 0
    assert "3 missing frames interpolated" in capsys.readouterr().out
    assert out.stat().st_size > 0


def test_a_focal_length_no_lens_has_is_warned_about(tmp_path) -> None:
    import joblib
    from test_formats import _phalp_records

    path = tmp_path / "track.pkl"
    joblib.dump(_phalp_records(), path)
    with pytest.warns(UserWarning, match=r"1e-09 px gives the 1920 x 1080 video .* of 180 deg"):
        physdyn.formats.read(path, focal=1e-9)


@pytest.mark.filterwarnings("ignore:.*3 poses for 6 frames")  # said as well, rightly
def test_a_droid_reconstruction_past_the_video_is_warned_about(tmp_path) -> None:
    from physdyn.formats import trajectory

    folder = tmp_path / "reconstruction"
    folder.mkdir()
    poses = np.tile([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (3, 1))
    np.save(folder / "poses.npy", poses)
    np.save(folder / "tstamps.npy", np.array([0.0, 100.0, 200.0]))
    with pytest.warns(UserWarning, match="run to frame 200 of a 6-frame video"):
        trajectory.load_camera(folder, frames=6, fps=30.0)


def test_a_movicam_array_that_is_a_folder_is_named(tmp_path) -> None:
    from physdyn.errors import InputError
    from physdyn.formats.movicam import read_movicam_sequence

    np.save(tmp_path / "cam_ext.npy", np.tile(np.eye(4), (5, 1, 1)))
    (tmp_path / "pred_con_gt.npy").mkdir()
    with pytest.raises(InputError, match=r"pred_con_gt\.npy: field '\(file\)'.*found a folder"):
        read_movicam_sequence(tmp_path)


def test_a_camera_or_focal_length_out_of_range_is_named(tmp_path) -> None:
    """A camera a thousand kilometres away, or a focal length that puts the person there,
    used to be reported as the track's pelvis out of range."""
    import joblib
    from test_formats import _phalp_records

    from physdyn.errors import InputError
    from physdyn.formats import trajectory

    path = tmp_path / "track.pkl"
    joblib.dump(_phalp_records(), path)
    c2w = np.tile(np.eye(4), (6, 1, 1))
    c2w[:, 0, 3] = 1e6
    far = trajectory.write_tum(tmp_path / "far.txt", np.arange(6) / 30.0, c2w)
    with pytest.raises(InputError, match=r"far\.txt: field 'translation'.*found 1e\+06 m"):
        physdyn.formats.read(path, camera=far, focal=1500.0)
    c2w[:, 0, 3] = 0.1 * np.arange(6)  # 10 cm per frame: metres, not millions
    near = trajectory.write_tum(tmp_path / "near.txt", np.arange(6) / 30.0, c2w)
    with pytest.raises(InputError, match=r"at camera_scale 1e\+09"):
        physdyn.formats.read(path, camera=near, focal=1500.0, camera_scale=1e9)
    with pytest.raises(InputError, match=r"field 'focal'.* away"), pytest.warns(UserWarning):
        physdyn.formats.read(path, focal=1e30)


def test_a_result_is_not_written_into_the_input_folder(tmp_path, capsys) -> None:
    """A result saved in a MoviCam folder would be read as the folder's motion by the next
    ``refine`` of it (a physdyn .npz comes first there)."""
    folder = tmp_path / "sequence"
    folder.mkdir()
    np.save(folder / "cam_ext.npy", np.tile(np.eye(4), (5, 1, 1)))
    out = folder / "refined.npz"
    _fails(capsys, ["refine", str(folder), "-o", str(out)], "a file outside the input folder")
    assert not out.exists()


def _api_cases():
    from physdyn import metrics
    from physdyn.contacts import ContactEstimator, foot_points_from_joints

    body = physdyn.Humanoid.default()
    forces, tau = np.zeros((3, 4, 3)), np.zeros((3, 75))
    return [
        (lambda: metrics.physics_diagnostics(forces, tau, mass="a"), "mass"),
        (lambda: metrics.physics_diagnostics(forces, tau, mu="a"), "mu"),
        (lambda: metrics.airborne_frames(forces, 0), "mass"),  # was all False, silently
        (lambda: metrics.airborne_frames(forces, "x"), "mass"),
        (lambda: body.q_from_smpl(np.ones((2, 24, 3, 3)), np.zeros((2, 3))), "poses"),
        (lambda: body.smpl_from_q(np.zeros((3, 99))), "zero quaternion at frame 0, joint 0"),
        (lambda: physdyn.Humanoid.from_height(170), "height"),  # centimetres
        (lambda: physdyn.Humanoid.default(mass=70000), "mass"),  # grams
        (lambda: ContactEstimator(enter_height="a"), "enter_height"),
        (lambda: ContactEstimator(still_time="a"), "still_time"),
        (lambda: foot_points_from_joints(np.zeros((2, 24, 3)), scale="a"), "scale"),
        (lambda: synthetic.walk(body, n_steps=2).resample("x"), "fps"),
    ]


@pytest.mark.parametrize("case", range(12))
def test_library_calls_refuse_bad_arguments_with_input_error(case: int) -> None:
    """Each of these escaped as a bare numpy / scipy error (or passed silently)."""
    call, field = _api_cases()[case]
    with pytest.raises(InputError, match=field):
        call()
