"""The README's usage snippets run as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_snippet_runs(tmp_path, monkeypatch, capsys) -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "the README has a python block"
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks[0], str(README), "exec"), {"__name__": "__readme__"})
    assert (tmp_path / "walk_refined.npz").is_file()
    assert "MPJPE" in capsys.readouterr().out


def test_readme_real_track_snippet_runs(tmp_path, monkeypatch) -> None:
    """The second block: a real PHALP track through the front-end, then refined."""
    from conftest import shared_file

    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert len(blocks) > 1 and "phalp_walk.pkl" in blocks[1]
    shared_file("estimator/phalp_walk.pkl")  # skips without ../shared/data
    monkeypatch.chdir(README.parent)  # the snippet's path is the repository root's
    space: dict = {"__name__": "__readme__"}
    exec(compile(blocks[1], str(README), "exec"), space)
    result = space["result"]
    assert result.n_frames == 67 and result.physics()["weight_share_mean"] > 0.8
