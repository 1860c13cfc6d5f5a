import os
import sys

from quartercar_recording import schemas

SHARE = os.path.join(sys.prefix, "share")


def _msg(pkg, name):
    with open(os.path.join(SHARE, pkg, "msg", name + ".msg"), encoding="utf-8") as f:
        return f.read()


def test_joint_state_definition_is_built_like_rosbag2():
    text = schemas.message_definition("sensor_msgs/msg/JointState")
    sep = "=" * 80
    expected = (_msg("sensor_msgs", "JointState")
                + "\n" + sep + "\nMSG: std_msgs/Header\n" + _msg("std_msgs", "Header")
                + "\n" + sep + "\nMSG: builtin_interfaces/Time\n"
                + _msg("builtin_interfaces", "Time"))
    assert text == expected
    assert text.count(sep + "\n") == 2
    assert "MSG: std_msgs/Header\n" in text and "MSG: builtin_interfaces/Time\n" in text


def test_imu_definition_lists_every_nested_type_once():
    text = schemas.message_definition("sensor_msgs/msg/Imu")
    blocks = schemas.split_definition(text)
    assert sorted(k for k in blocks if k) == [
        "builtin_interfaces/Time", "geometry_msgs/Quaternion", "geometry_msgs/Vector3",
        "std_msgs/Header"]
    assert blocks["geometry_msgs/Vector3"] == _msg("geometry_msgs", "Vector3") + "\n"


def test_primitive_only_type_has_no_separator():
    assert schemas.message_definition("std_msgs/msg/Float64") == _msg("std_msgs", "Float64")


def test_unknown_type_raises_schema_error():
    import pytest
    with pytest.raises(schemas.SchemaError, match="no .msg definition"):
        schemas.message_definition("nope_msgs/msg/Nothing")
    with pytest.raises(schemas.SchemaError, match="not of the form"):
        schemas.message_definition("garbage")


def test_type_hash_is_rihs01():
    assert schemas.type_hash("sensor_msgs/msg/JointState").startswith("RIHS01_")
