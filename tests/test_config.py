"""Config presets and their JSON / TOML round trips."""

from __future__ import annotations

import pytest

from physdyn.config import PRESETS, Config
from physdyn.errors import InputError


@pytest.mark.parametrize("name", PRESETS)
def test_round_trips(name: str, tmp_path) -> None:
    cfg = Config.preset(name)
    assert Config.from_json(cfg.to_json()) == cfg
    assert Config.from_toml(cfg.to_toml()) == cfg
    for suffix in (".json", ".toml"):
        path = cfg.save(tmp_path / f"c{suffix}")
        assert Config.load(path) == cfg


def test_presets_are_what_they_claim() -> None:
    paper = Config.paper()
    assert (paper.kp_ang, paper.kd_ang, paper.kp_lin, paper.kd_lin) == (2400, 60, 3600, 60)
    assert paper.root == "hard" and paper.lin_mode == "velocity" and not paper.ang_feedforward
    assert paper.gate_distance is None and paper.root_lead == "explicit"
    assert not paper.lin_extremities
    default = Config.default()
    assert default.root == "soft" and default.lin_mode == "relative"
    assert default.w_drift > 0 and default.w_touch > 0 and paper.w_touch == 0
    assert (default.kp_ang, default.kd_ang) == (900, 60) and default.gate_distance == 0.03
    assert default.kd_ang / 60.0 < 1.5  # stable damping at the 60 Hz internal rate
    assert Config.only_angular().w_lin == 0 and Config.only_angular().w_ang == 1
    assert Config.only_linear().w_ang == 0 and Config.only_linear().w_lin == 1
    ns = Config.no_scene_no_root()
    assert not ns.use_scene and ns.root == "off"


def test_bad_config() -> None:
    with pytest.raises(InputError, match="w_tau"):
        Config(w_tau=-1.0)
    with pytest.raises(InputError, match="root"):
        Config(root="sometimes")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="unknown key"):
        Config.from_dict({"kp_angle": 3.0})
    with pytest.raises(InputError, match="preset"):
        Config.preset("best")
    with pytest.raises(InputError, match="TOML"):
        Config.from_toml("[physdyn\nkp = 1")
