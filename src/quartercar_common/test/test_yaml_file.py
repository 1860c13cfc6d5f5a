"""The YAML reader: plain data, and the line of every key and value, counted by hand in the texts below."""
import subprocess
import sys

import pytest

from quartercar_common.yaml_file import YamlFileError, read_yaml

NESTED = """\
# a comment: line 1
name: demo
set:
  kp: 3000.0
  nested:
    deep: 1
swaps:
  - [2.5, passive]
  - - 4.0
    - pid
flow: {a: 1, b: [x, y]}
"""


def write(tmp_path, text, name="file.yaml"):
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return str(path)


def test_plain_data_with_the_line_of_every_key_and_value(tmp_path):
    document = read_yaml(write(tmp_path, NESTED))
    assert document.data == {"name": "demo", "set": {"kp": 3000.0, "nested": {"deep": 1}},
                             "swaps": [[2.5, "passive"], [4.0, "pid"]], "flow": {"a": 1, "b": ["x", "y"]}}
    assert document.line() == 2                                     # the document starts at its first key
    assert document.key_line(("set",)) == 3 and document.line(("set",)) == 4
    assert document.line(("set", "kp")) == 4
    assert document.key_line(("set", "nested")) == 5 and document.line(("set", "nested")) == 6
    assert document.key_line(("set", "nested", "deep")) == 6
    assert document.key_line(("swaps",)) == 7 and document.line(("swaps",)) == 8
    assert [document.line(("swaps", i)) for i in (0, 1)] == [8, 9]
    assert [document.line(("swaps", 1, i)) for i in (0, 1)] == [9, 10]
    assert document.key_line(("swaps", 1)) == 9                     # a list item has no key: its own line
    assert document.line(("flow", "b", 1)) == 11
    assert document.get(("swaps", 1, 1)) == "pid"


def test_an_absent_path_takes_the_line_of_what_encloses_it(tmp_path):
    document = read_yaml(write(tmp_path, NESTED))
    assert document.line(("set", "nested", "missing", 3)) == 6
    assert document.line(("no_such_key",)) == 2
    with pytest.raises(KeyError):
        document.get(("set", "ki"))


def test_fail_names_the_file_and_the_line_of_the_value_or_its_key(tmp_path):
    path = write(tmp_path, NESTED)
    document = read_yaml(path)
    with pytest.raises(YamlFileError) as error:
        document.fail(("swaps", 1, 1), "no such controller")
    assert str(error.value) == f"{path}:10: no such controller"
    assert document.where(("set", "nested"), at_key=True) == f"{path}:5"
    assert document.where(("set", "nested")) == f"{path}:6"


def test_errors_are_of_the_callers_class(tmp_path):
    class OwnError(ValueError):
        pass

    document = read_yaml(write(tmp_path, "a: 1\n"), error=OwnError)
    with pytest.raises(OwnError, match=r"file.yaml:1: bad a$"):
        document.fail(("a",), "bad a")
    with pytest.raises(OwnError, match="cannot read"):
        read_yaml(str(tmp_path / "missing.yaml"), error=OwnError)


def test_merge_keys_are_merged_and_a_key_of_the_mapping_itself_wins(tmp_path):
    document = read_yaml(write(tmp_path, "base: &b {x: 1, y: 2}\nderived:\n  <<: *b\n  y: 3\n"))
    assert document.data["derived"] == {"x": 1, "y": 3}
    assert document.key_line(("derived", "y")) == 4 and document.key_line(("derived", "x")) == 1


def test_an_empty_file_is_none_at_line_1(tmp_path):
    document = read_yaml(write(tmp_path, "# only a comment\n"))
    assert document.data is None and document.line() == 1


@pytest.mark.parametrize("text,line,problem", [
    ("a: 1\nb: [1, 2\n", 3, "expected ',' or ']', but got '<stream end>'"),
    ("a: 1\n  b: 2\n", 2, "mapping values are not allowed here"),
    ("a: 1\nb:\n  c: 1\n  c: 2\n", 4, "duplicate key 'c'"),
    ("a:\n  - 1\n  - !meters 5\n", 3, "could not determine a constructor for the tag '!meters'"),
    ("a: 1\n? [1, 2]\n: x\n", 2, "found unhashable key"),
    ("a: &loop [1, *loop]\n", 1, "recursive alias (a collection that contains itself)"),
    ("a: 1\n---\nb: 2\n", 2, "a second document starts here; a file holds one"),
])
def test_a_malformed_document_is_one_line_with_the_line_of_the_problem(tmp_path, text, line, problem):
    path = write(tmp_path, text)
    with pytest.raises(YamlFileError) as error:
        read_yaml(path)
    assert str(error.value) == f"{path}:{line}: malformed YAML: {problem}"


def test_a_forbidden_character_is_named_with_its_line(tmp_path):
    path = write(tmp_path, "a: 1\nb: c\x07\n")
    with pytest.raises(YamlFileError) as error:
        read_yaml(path)
    assert str(error.value) == (f"{path}:2: malformed YAML: unacceptable character #x0007: "
                                "special characters are not allowed")


def test_the_reader_imports_without_rclpy():
    code = ("import sys, quartercar_common.yaml_file, quartercar_common.params_file; "
            "sys.exit('rclpy' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code], timeout=60).returncode == 0


def test_a_missing_a_non_text_and_a_directory_file_are_named(tmp_path):
    missing = str(tmp_path / "missing.yaml")
    with pytest.raises(YamlFileError) as error:
        read_yaml(missing)
    assert str(error.value) == f"{missing}: cannot read: No such file or directory"
    binary = write(tmp_path, b"a: \xff\n")
    with pytest.raises(YamlFileError) as error:
        read_yaml(binary)
    assert str(error.value) == f"{binary}: cannot read: not UTF-8 text (byte 3)"
    with pytest.raises(YamlFileError) as error:
        read_yaml(str(tmp_path))
    assert str(error.value) == f"{tmp_path}: cannot read: Is a directory"


@pytest.mark.parametrize("text,value", [
    ("1e4", 10000.0), ("1.0e4", 10000.0), ("1E4", 10000.0), ("-2e-3", -0.002), ("1.0e308", 1e308),
    ("1_000", 1000), ("1_000.5", 1000.5), (".5", 0.5), ("010", 10), ("0o17", 15), ("0x1F", 31),
    ("-.inf", float("-inf")), ("1:30", "1:30"), ("1__0", "1__0"), ("1e4x", "1e4x"), ("true", True)])
def test_numbers_are_read_as_yaml_1_2_reads_them(tmp_path, text, value):
    """YAML 1.2's core schema, not PyYAML's YAML 1.1: 1e4 is a number, 010 is ten, 1:30 is text."""
    data = read_yaml(write(tmp_path, f"value: {text}\n")).data["value"]
    assert data == value and type(data) is type(value)


def billion_laughs(levels=9):
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, levels + 1)]
    return "\n".join(lines) + "\n"


def read_capped(path, memory_bytes=1 << 30, *extra):
    """read_yaml(path) in a child process capped at memory_bytes and 20 s: what it printed, or how it failed."""
    script = ("import resource, sys\n"
              f"resource.setrlimit(resource.RLIMIT_AS, ({memory_bytes}, {memory_bytes}))\n"
              "from quartercar_common.yaml_file import read_yaml\n"
              "try:\n"
              f"    read_yaml(sys.argv[1]{''.join(extra)})\n"
              "    print('read')\n"
              "except ValueError as error:\n"
              "    print(error)\n")
    return subprocess.run([sys.executable, "-c", script, path], capture_output=True, text=True, timeout=20)


def test_a_billion_laughs_is_refused_at_the_alias_that_overflows_in_bounded_memory(tmp_path):
    path = write(tmp_path, billion_laughs())
    result = read_capped(path)
    # a5's aliases would make a4's 9**4 values 9**5 (> MAX_NODES in all): the line of a5, the sixth
    assert result.stdout.strip() == f"{path}:6: malformed YAML: more than 100000 values once the aliases are expanded"
    assert result.returncode == 0, result.stderr


def test_aliases_that_stay_small_are_read(tmp_path):
    document = read_yaml(write(tmp_path, billion_laughs(levels=3)))
    assert len(document.data["a3"]) == 9 and document.data["a3"][8][8][8] == ["lol"] * 9


def test_nesting_a_thousand_levels_deep_is_refused_with_file_and_line(tmp_path):
    block = "top:\n" + "".join("  " * i + f"k{i}:\n" for i in range(1, 1000)) + "  " * 1000 + "leaf: 1\n"
    path = write(tmp_path, block)
    with pytest.raises(YamlFileError) as error:
        read_yaml(path)
    # the top mapping is level 1 and k99's value (k100 onwards) would be level 101: the mark is k99's line
    assert str(error.value) == f"{path}:100: malformed YAML: nested deeper than 100 levels"
    flow = write(tmp_path, "x: " + "[" * 1000 + "]" * 1000 + "\n", "flow.yaml")
    with pytest.raises(YamlFileError, match=r"flow.yaml:1: malformed YAML: nested deeper than 100 levels$"):
        read_yaml(flow)


def test_a_params_file_may_hold_no_alias_as_rcl_refuses_them(tmp_path):
    path = write(tmp_path, "/**:\n  ros__parameters:\n    kp: &gain 3000.0\n    ki: *gain\n")
    assert read_yaml(path).data["/**"]["ros__parameters"]["ki"] == 3000.0
    with pytest.raises(YamlFileError, match=r"file.yaml:4: malformed YAML: an alias \(\*NAME\): a ROS params file"):
        read_yaml(path, aliases=False)
