"""Loading and validating platform geometries."""

from __future__ import annotations

import numpy as np
import pytest

from stewart_gui.core.geometry import GeometryError, PlatformGeometry, rotation_matrix


def test_default_geometry_arrays():
    g = PlatformGeometry.default()
    assert g.base_joints.shape == (6, 3) and g.platform_joints.shape == (6, 3)
    assert np.allclose(np.linalg.norm(g.base_joints[:, :2], axis=1), 65.43)
    assert np.allclose(np.linalg.norm(g.platform_joints[:, :2], axis=1), 76.35)
    assert g.servo_beta_deg.shape == (6,)
    assert g.horn_length == 36.0 and g.rod_length == 125.0
    assert 100 < g.home_height < 125


def test_toml_round_trip(tmp_path):
    g = PlatformGeometry.default()
    path = tmp_path / "g.toml"
    path.write_text(g.to_toml())
    back = PlatformGeometry.from_toml(path)
    assert back == g
    assert back.calibration == g.calibration


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda d: d["servos"].pop("rod_length_mm"), "servos.rod_length_mm"),
        (lambda d: d["servos"].__setitem__("horn_length_mm", -3), "servos.horn_length_mm"),
        (lambda d: d["base"].__setitem__("radius_mm", 0), "base.radius_mm"),
        (lambda d: d["servos"].__setitem__("rod_length_mm", 20.0), "servos.rod_length_mm"),
        (
            lambda d: d["platform"].__setitem__("joint_angles_deg", [1, 2, 3]),
            "platform.joint_angles_deg",
        ),
        (lambda d: d.pop("base"), "[base]"),
        (lambda d: d["servos"].__setitem__("beta_deg", "north"), "servos.beta_deg"),
    ],
)
def test_bad_geometry_is_refused_naming_the_field(tmp_path, edit, field):
    data = PlatformGeometry.default().to_dict()
    edit(data)
    import tomli_w

    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(data))
    with pytest.raises(GeometryError, match=field.replace("[", r"\[").replace("]", r"\]")):
        PlatformGeometry.from_toml(path)


def test_malformed_toml_names_the_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[base\nradius_mm = ")
    with pytest.raises(GeometryError, match="broken.toml"):
        PlatformGeometry.from_toml(path)


def test_rotation_is_z_y_x_and_orthonormal():
    r = rotation_matrix(10, 20, 30)
    assert np.allclose(r @ r.T, np.eye(3)) and np.isclose(np.linalg.det(r), 1)

    def axis_rotation(axis, angle_deg):
        c, s = np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))
        i, j = [k for k in range(3) if k != axis]
        m = np.eye(3)
        m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
        return m if axis != 1 else m.T  # about y the signs are the other way round

    rx, ry, rz = (lambda a, k=k: axis_rotation(k, a) for k in range(3))
    assert np.allclose(r, rz(30) @ ry(20) @ rx(10))
