"""Each script in examples/ runs (offline, fast arguments) and prints what it promises."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

CASES = {
    "refine_4dhumans_flat_floor.py": ([], ["data:", "floor fit:", "refined", "Foot sliding"]),
    "refine_on_stairs.py": (["--steps", "7"], ["climbs to y = 0.45 m", "Foot sliding", "refined "]),
    "compare_presets.py": (
        ["--steps", "2", "--markdown"],
        ["| paper |", "| default |", "| only_angular |", "| only_linear |", "| no_scene_no_root |"],
    ),
    "inverse_dynamics_of_mocap.py": (
        ["--frames", "120"],
        ["knee torque: peak", "root residual force", "feet carry"],
    ),
    "export_bvh_amass.py": (["--steps", "2"], ["motion.bvh", "motion_amass.npz", "contacts.csv"]),
    "correct_estimate_tilt.py": (
        ["--seconds", "4", "--out", "plots"],
        ["data:", "tilt_correction off ", "on (default)", "up axis", "tilt_error.png"],
    ),
    "stand_a_stair_climb_on_footholds.py": (
        ["--out", "plots", "--no-viewer"],
        ["data:", "footholds: floor + ", "one floor:", "footholds:", "footholds.png"],
    ),
    "lock_sliding_feet.py": (
        ["--seconds", "4", "--out", "plots"],
        ["data:", "foot_lock 0 ", "foot_lock 0.75 (default)", "feet carry", "foot_sliding.png"],
    ),
}


def test_every_example_is_tested():
    assert {p.name for p in EXAMPLES.glob("*.py") if not p.name.startswith("_")} == set(CASES)


def _run(name: str, args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=60,
    )


@pytest.mark.parametrize("name", sorted(CASES))
def test_example_runs(name, tmp_path):
    args, expected = CASES[name]
    proc = _run(name, args, tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for line in expected:
        assert line in proc.stdout, (line, proc.stdout)
    doc = (EXAMPLES / name).read_text().split('"""')[1]
    assert "Run::" in doc and "shows" in doc


@pytest.mark.parametrize(
    ("name", "args", "said"),
    [
        ("refine_on_stairs.py", ["--rise", "-0.1"], "argument --rise: expected a positive number"),
        ("refine_on_stairs.py", ["--out", "a.txt"], "expected a name ending in .npz"),
        ("compare_presets.py", ["--steps", "0"], "expected a positive integer, found 0"),
        ("lock_sliding_feet.py", ["--seconds", "nan"], "expected a finite number, found nan"),
        ("correct_estimate_tilt.py", ["--seconds", "0.02"], "a walk of at least 10 frames"),
        ("inverse_dynamics_of_mocap.py", ["--frames", "1"], "0 (all) or at least 3"),
    ],
)
def test_example_refuses_bad_arguments_in_one_line(name, args, said, tmp_path):
    proc = _run(name, args, tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    assert said in proc.stderr and f"{name}: error: " in proc.stderr, proc.stderr
    assert not list(tmp_path.iterdir())  # nothing written
