"""InputError checks added with the docstring pass: umeyama, Scene queries, world_rotation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from physdyn.errors import InputError
from physdyn.frontend import world_rotation
from physdyn.scene import Scene
from physdyn.transforms import umeyama


def test_umeyama_names_a_wrong_shape_and_nan() -> None:
    pts = np.random.default_rng(0).normal(size=(5, 3))
    with pytest.raises(InputError) as err:
        umeyama(np.zeros((5, 2)), pts)
    assert err.value.source == "umeyama" and err.value.field == "src"
    assert "(T, 3)" in err.value.expected and "(5, 2)" in err.value.found
    bad = pts.copy()
    bad[2, 1] = np.nan
    with pytest.raises(InputError) as err:
        umeyama(pts, bad)
    assert err.value.field == "dst" and "NaN" in err.value.found
    # Valid input still fits exactly.
    R = Rotation.from_rotvec([0.1, 0.2, 0.3]).as_matrix()
    sim = umeyama(pts, 2.0 * pts @ R.T + 1.0)
    np.testing.assert_allclose([sim.s, *sim.t], [2.0, 1.0, 1.0, 1.0], atol=1e-9)


@pytest.mark.parametrize(
    "scene", [Scene.flat(), Scene.box((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), resolution=16)]
)
def test_scene_queries_name_non_numeric_coordinates(scene: Scene) -> None:
    with pytest.raises(InputError) as err:
        scene.height("a", 0.0)
    assert err.value.field == "x" and "'a'" in err.value.found
    with pytest.raises(InputError) as err:
        scene.normal(0.0, ["x"])
    assert err.value.field == "z"
    with pytest.raises(InputError) as err:
        scene.height([[0.0, 1.0], [2.0]], 0.0)  # ragged
    assert err.value.field == "x"
    assert float(scene.height(0.5, 0.5)) == pytest.approx(0.0 if scene.is_flat else 1.0)
    with pytest.raises(InputError) as err:
        scene.exact_height("a", np.zeros(1))
    assert err.value.field == "x"


def test_world_rotation_refuses_a_matrix_that_is_not_a_rotation() -> None:
    for bad in (2.0 * np.eye(3), np.diag([1.0, 1.0, -1.0]), np.ones((3, 3))):
        with pytest.raises(InputError) as err:
            world_rotation(bad)
        assert err.value.field == "world" and "rotation" in err.value.expected
    R = Rotation.from_rotvec([0.3, -0.2, 0.1]).as_matrix()
    np.testing.assert_array_equal(world_rotation(R), R)
    with pytest.raises(InputError):
        world_rotation(np.eye(2))
