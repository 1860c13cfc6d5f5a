"""The params-file check the nodes and the command line run before rclpy reads a file."""
import pytest

from quartercar_common.node_support import StartupError
from quartercar_common.node_support import check_params_files as node_check_params_files
from quartercar_common.params_file import ParamsFileError, check_params_files, read_params_file


def write(tmp_path, text, name="params.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_the_parameters_by_node_name(tmp_path):
    path = write(tmp_path, "/**:\n  ros__parameters:\n    kp: 2000.0\npid2:\n  ros__parameters: {ki: 3.0}\n")
    assert read_params_file(path) == {"/**": {"kp": 2000.0}, "pid2": {"ki": 3.0}}


@pytest.mark.parametrize("text,line,message", [
    ("/**:\n  ros__parameters:\n    kp: [1, 2\n    ki: 3\n", 4, "malformed YAML: expected ',' or ']'"),
    ("\n- kp\n", 2, "params file must map node names to 'ros__parameters'"),
    ("/**:\n  ros__parameters: {kp: 1.0}\npid2:\n  kp: 2.0\n", 3, "node 'pid2' has no 'ros__parameters' mapping"),
    ("pid2:\n  ros__parameters:\n    - kp\n", 3, "'ros__parameters' of 'pid2' must be a mapping"),
])
def test_a_malformed_params_file_names_its_line(tmp_path, text, line, message):
    path = write(tmp_path, text)
    with pytest.raises(ParamsFileError) as error:
        read_params_file(path)
    assert str(error.value).startswith(f"{path}:{line}: {message}"), str(error.value)


def test_every_params_file_after_ros_args_is_checked(tmp_path):
    good = write(tmp_path, "/**:\n  ros__parameters: {kp: 1.0}\n", "good.yaml")
    missing = str(tmp_path / "missing.yaml")
    check_params_files(["pid_controller", "--params-file", missing])  # not a ROS argument: not ours to check
    check_params_files(["pid_controller", "--ros-args", "--params-file", good])
    with pytest.raises(ParamsFileError, match=f"^{missing}: cannot read: No such file or directory$"):
        check_params_files(["pid_controller", "--ros-args", "--params-file", good, "--params-file", missing])
    with pytest.raises(ParamsFileError, match="^--params-file needs a file name$"):
        check_params_files(["pid_controller", "--ros-args", "--params-file"])


def test_the_node_start_up_gets_the_same_message_as_a_startup_error(tmp_path):
    missing = str(tmp_path / "missing.yaml")
    with pytest.raises(StartupError, match=f"^{missing}: cannot read: No such file or directory$"):
        node_check_params_files(["plant_node", "--ros-args", "--params-file", missing])
