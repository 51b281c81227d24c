"""The shared live-source pieces (footfall.client.sources.live) that need no socket."""

from __future__ import annotations

import numpy as np
import pytest

from footfall.client.sources.live import axis_change, body_ids, parse_live_spec
from footfall.client.sources.rotations import quaternion_from_matrix


def test_parse_live_spec_splits_options_ids_and_the_default_port() -> None:
    spec = parse_live_spec(
        "natnet://239.255.42.99?waist=1&head=2&up=z&wait=1.5&version=4.0",
        "natnet",
        default_port=1511,
        option_keys=("version", "interface"),
    )
    assert (spec.host, spec.port, spec.up, spec.wait_timeout_s) == ("239.255.42.99", 1511, "z", 1.5)
    assert spec.options == {"version": "4.0"}
    assert spec.body_map == {"waist": "1", "head": "2"}
    explicit = parse_live_spec("dtrack://0.0.0.0:5000", "dtrack")
    assert (explicit.port, explicit.up, explicit.wait_timeout_s) == (5000, None, None)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("dtrack://0.0.0.0", "spec: expected dtrack://HOST:PORT, got 'dtrack://0.0.0.0'"),
        ("natnet://0.0.0.0:5000", "spec: expected dtrack://HOST:PORT, got 'natnet://"),
        ("dtrack://0.0.0.0:65536", "spec: expected dtrack://HOST:PORT, PORT in 0-65535"),
    ],
)
def test_parse_live_spec_errors(spec: str, message: str) -> None:
    with pytest.raises(ValueError) as error:
        parse_live_spec(spec, "dtrack")
    assert message in str(error.value)


def test_body_ids_over_defaults_and_waist_for_pelvis() -> None:
    defaults = {"pelvis": 0, "head": 1, "left_hand": 2, "right_hand": 3}
    assert body_ids({"waist": "7", "head": 5}, defaults) == {
        "pelvis": 7,
        "head": 5,
        "left_hand": 2,
        "right_hand": 3,
    }
    with pytest.raises(ValueError, match="expected a marker id for each of .*, missing left_hand"):
        body_ids({"waist": 1, "head": 2, "right_hand": 3}, id_name="marker id")


def test_axis_change_maps_y_up_to_z_up_as_a_rotation() -> None:
    change = axis_change("y")
    np.testing.assert_array_equal(change @ [0.0, 1.0, 0.0], [0.0, 0.0, 1.0])  # up stays up
    np.testing.assert_array_equal(change @ [1.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    assert np.linalg.det(change) == pytest.approx(1.0)
    np.testing.assert_array_equal(axis_change("z"), np.eye(3))
    # a quarter turn about the tracker's up is a yaw about the room's z
    turn_about_y = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    yaw = quaternion_from_matrix(change @ turn_about_y @ change.T)
    np.testing.assert_allclose(yaw, [np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)], atol=1e-12)
