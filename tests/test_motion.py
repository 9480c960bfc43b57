"""Motion: what the constructor and the motion-file loader accept, and the one error
(naming the source and the field) for everything else."""

from __future__ import annotations

import numpy as np
import pytest

from physdyn.errors import InputError
from physdyn.motion import Motion

T = 4
POSES = np.zeros((T, 24, 3))
PELVIS = np.zeros((T, 3)) + [0.0, 0.9, 0.0]


def _err(**kw) -> InputError:
    args = {"poses": POSES, "pelvis": PELVIS, "fps": 30.0, "source": "clip", **kw}
    with pytest.raises(InputError) as info:
        Motion(**args)
    return info.value


@pytest.mark.parametrize(
    ("kw", "field", "found"),
    [
        ({"fps": "x"}, "fps", "text 'x'"),
        ({"fps": np.array([120.0, 60.0])}, "fps", "shape (2,)"),
        ({"fps": None}, "fps", "None"),
        ({"height": "tall"}, "height", "text 'tall'"),
        ({"poses": [[0.0] * 72, [0.0] * 70]}, "poses", "ragged"),
        ({"poses": np.array(["a"] * 10)}, "poses", "text 'a'"),
        ({"pelvis": [["a", "b", "c"]] * T}, "pelvis", "text 'a'"),
        ({"confidence": np.full(T, 5.0)}, "confidence", "5 at frame 0 (4 such entries)"),
        ({"confidence": np.full(T, np.nan)}, "confidence", "NaN/inf"),
        ({"contacts": np.full((T, 4), np.nan)}, "contacts", "nan at frame 0, column 0"),
        ({"contacts": np.full((T, 4), -1.0)}, "contacts", "-1 at frame 0, column 0"),
        ({"betas": ["a"]}, "betas", "text 'a'"),
        ({"betas": [np.inf]}, "betas", "NaN/inf"),
        ({"betas": np.zeros((T, 10))}, "betas", "shape (4, 10)"),
        # Finite but absurd: a corrupt value, or other units.
        (
            {"pelvis": PELVIS + [[0, 0, 0], [0, 1e300, 0], [0, 0, 0], [0, 0, 0]]},
            "pelvis",
            "1e+300 at frame 1",
        ),
        (
            {"poses": np.where(np.arange(T)[:, None, None] == 2, 1e9, POSES)},
            "poses",
            "1e+09 at frame 2, joint 0",
        ),
        ({"fps": 1e-3}, "fps", "0.001"),
        ({"height": 175.0}, "height", "175"),
        ({"mass": 1500.0}, "mass", "1500"),
    ],
)
def test_bad_fields_name_the_field(kw, field, found):
    e = _err(**kw)
    assert (e.source, e.field) == ("clip", field)
    assert found in e.found
    assert str(e).startswith(f"clip: field '{field}': expected ")


def test_numbers_of_any_numeric_type_are_accepted():
    m = Motion(
        POSES.astype(np.float32), PELVIS.astype(int), fps=np.array(30), height=np.float32(1.7)
    )
    assert (m.fps, m.height) == (30.0, pytest.approx(1.7)) and isinstance(m.fps, float)
    m = Motion(POSES, PELVIS, fps=30, contacts=np.ones((T, 4), bool), confidence=[0, 0.5, 1, 1])
    assert m.contacts.dtype == np.float64 and m.confidence.tolist() == [0, 0.5, 1, 1]


def test_rotation_matrices_nan_frame_is_missing_and_bad_matrix_is_an_error():
    R = np.tile(np.eye(3), (T, 24, 1, 1))
    R[2, 5] = np.nan  # an estimator's lost frame
    m = Motion(R, PELVIS, fps=30.0)
    assert m.missing.tolist() == [False, False, True, False]
    assert np.all(m.poses[~m.missing] == 0)
    R[1, 3] = 0.0  # not a rotation: scipy would say "Non-positive determinant"
    e = _err(poses=R)
    assert e.field == "poses" and "det 0 at frame 1, joint 3" in e.found


def _save(path, **arrays):
    base = {"poses": POSES, "pelvis": PELVIS, "fps": np.asarray(30.0)}
    np.savez(path, **{**base, **arrays})
    return path


@pytest.mark.parametrize(
    ("arrays", "field", "found"),
    [
        ({"fps": np.array([120, 60])}, "fps", "shape (2,)"),
        ({"fps": np.asarray("fast")}, "fps", "text 'fast'"),
        ({"poses": np.array(["a"] * 10)}, "poses", "text 'a'"),
        ({"poses": np.array([{"a": 1}], dtype=object)}, "poses", "an object (pickled) array"),
        ({"mass": np.asarray(-70.0)}, "mass", "-70.0"),
    ],
)
def test_load_names_the_file_and_field(tmp_path, arrays, field, found):
    p = _save(tmp_path / "m.npz", **arrays)
    with pytest.raises(InputError) as info:
        Motion.load(p)
    assert (info.value.source, info.value.field) == (str(p), field)
    assert found in info.value.found


def test_load_says_what_a_non_npz_file_is(tmp_path):
    good = _save(tmp_path / "m.npz")
    assert Motion.load(good).n_frames == T
    cut = tmp_path / "cut.npz"
    cut.write_bytes(good.read_bytes()[:300])
    (tmp_path / "t.npz").write_text("hello world\n")
    (tmp_path / "e.npz").write_bytes(b"")
    (tmp_path / "w.npz").write_text("HIERARCHY\nROOT Hips\n")
    for name, found in [
        ("cut.npz", "a truncated or corrupt zip file"),
        ("t.npz", "a text file starting 'hello world'"),
        ("e.npz", "an empty file"),
        ("w.npz", "a BVH motion capture file"),
    ]:
        with pytest.raises(InputError) as info:
            Motion.load(tmp_path / name)
        e = info.value
        assert (e.field, e.found) == ("(file)", found)
        assert e.expected == "a physdyn motion .npz (poses, pelvis, fps)"


def test_repr_is_a_summary_not_the_arrays() -> None:
    """`print(motion)` / `print(result)` gave hundreds of lines of arrays."""
    import physdyn
    from physdyn import synthetic

    body = physdyn.Humanoid.default()
    walk = synthetic.walk(body, n_steps=2)
    result = physdyn.refine(walk.slice(0, 20), body=body, progress=False)
    for obj, words in (
        (walk, [f"{walk.n_frames} frames at 60 fps", "joints", "height 1.7 m"]),
        (result, ["20 frames at 60 fps", "'default'", "1.70 m", "20 frames solved"]),
    ):
        text = repr(obj)
        assert len(text) < 300 and "\n" not in text and all(w in text for w in words), text
