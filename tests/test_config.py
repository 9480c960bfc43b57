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


def test_config_rejects_wrong_types_and_values(tmp_path) -> None:
    """Every field is checked against its type: numbers finite and non-negative, integers
    whole, switches true or false; a file's error names the file."""
    cases = (
        ({"w_root": -1}, "w_root': expected a finite, non-negative number, found -1"),
        ({"w_root": "abc"}, "w_root': expected a number, found 'abc'"),
        ({"w_root": float("nan")}, "expected a finite, non-negative number, found nan"),
        ({"gate_distance": "x"}, "gate_distance': expected a number or none"),
        ({"max_iter": 2.5}, "max_iter': expected an integer, found 2.5"),
        ({"active_set_trials": float("inf")}, "expected a finite, non-negative number, found inf"),
        ({"tilt_correction": 1}, "tilt_correction': expected true or false, found 1"),
    )
    for kw, said in cases:
        with pytest.raises(InputError) as err:
            Config(**kw)
        assert said in str(err.value), str(err.value)
    whole = Config(w_root=3, max_iter=50.0)
    assert isinstance(whole.w_root, float) and isinstance(whole.max_iter, int)
    assert Config(gate_distance=None).gate_distance is None
    path = tmp_path / "bad.toml"
    path.write_text("[physdyn]\nw_root = -1\n")
    with pytest.raises(InputError) as err:
        Config.load(path)
    assert str(err.value).startswith(f"{path}: field 'w_root'")
