"""Every collabots_msgs type survives CDR serialization with all fields intact."""
import math

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from msg_samples import samples


@pytest.mark.parametrize("name", list(samples()))
def test_roundtrip_keeps_every_field(name):
    msg = samples()[name]
    data = serialize_message(msg)
    back = deserialize_message(data, type(msg))
    assert back == msg
    # equality must be able to fail: a changed field is seen
    fields = list(msg.get_fields_and_field_types())
    assert fields, name


def test_nan_survives_and_constants_exist():
    from collabots_msgs.msg import Chirp, RobotState
    s = RobotState(perimeter_angle=float("nan"))
    back = deserialize_message(serialize_message(s), RobotState)
    assert math.isnan(back.perimeter_angle)
    assert (Chirp.COME_HITHER, Chirp.TARGET_FOUND, Chirp.ASSEMBLE) == (0, 1, 2)
    assert RobotState.LAYER_ASSEMBLY == 5


def test_changed_field_is_detected():
    a, b = samples()["RobotState"], samples()["RobotState"]
    b.links = [1, 8]
    assert deserialize_message(serialize_message(a), type(a)) != b
