"""Interface definitions (.msg/.srv/.action files) from the packages' share directories, for `ros2 interface show`.

The lookup is rosidl_runtime_py's `get_interface_path` (not installed here): the package's prefix from the ament
resource index, then `<prefix>/share/<pkg>/<ns>/<Name>.<ns>`, else `.idl`. The message wheels install their
index and share directories into the venv, which is not on AMENT_PREFIX_PATH, so the venv (sys.prefix) is
searched after AMENT_PREFIX_PATH. Lines are parsed with rosidl_adapter's parser, as ros2interface does.
"""
from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass

from quartercar_ros2cli.api import CliError

RESOURCE_INDEX = os.path.join("share", "ament_index", "resource_index")


def prefixes() -> list[str]:
    """Install prefixes to search: AMENT_PREFIX_PATH's, then the venv's."""
    paths = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return list(dict.fromkeys(paths + [sys.prefix]))


def package_prefix(package: str) -> str | None:
    """The prefix holding `package` in its ament resource index, or None."""
    for prefix in prefixes():
        if os.path.isfile(os.path.join(prefix, RESOURCE_INDEX, "packages", package)):
            return prefix
    return None


def interface_types() -> list[str]:
    """Every 'pkg/ns/Name' of the indexed interface packages (rosidl_interfaces resources), sorted."""
    types = set()
    for prefix in prefixes():
        index = os.path.join(prefix, RESOURCE_INDEX, "rosidl_interfaces")
        if not os.path.isdir(index):
            continue
        for package in os.listdir(index):
            with open(os.path.join(index, package), encoding="utf-8") as stream:
                for line in stream.read().splitlines():
                    stem, _, extension = line.rpartition(".")
                    namespace = stem.split("/")[0]
                    if extension in ("msg", "srv", "action") and extension == namespace:
                        types.add(f"{package}/{stem}")
    return sorted(types)


def interface_path(name: str) -> str:
    """The definition file of 'pkg/msg/Name' (rosidl_runtime_py's rules and messages)."""
    parts = name.split("/")
    if len(parts) < 2:
        raise CliError(f"Invalid name '{name}'. Expected at least two parts separated by '/'")
    if not all(parts):
        raise CliError(f"Invalid name '{name}'. Must not contain empty parts")
    if ".." in parts:
        raise CliError(f"Invalid name '{name}'. Must not contain '..'")
    prefix = package_prefix(parts[0])
    if prefix is None:
        raise CliError(f"Unknown package '{parts[0]}'")
    path = os.path.join(prefix, "share", name)
    if len(parts[-1].rsplit(".", 1)) == 1:
        if os.path.exists(f"{path}.{parts[-2]}"):
            return f"{path}.{parts[-2]}"
        path += ".idl"
    if not os.path.exists(path):
        raise CliError(f"Could not find the interface '{path}'")
    return path


@dataclass
class InterfaceLine:
    """One line of a definition file, as ros2interface's InterfaceTextLine sees it."""
    text: str
    is_comment: bool = False
    trailing_comment: str | None = None
    nested_type: str | None = None      # 'pkg/msg/Name' of a field of a message type

    def without_comment(self) -> str:
        if self.trailing_comment is None:
            return self.text
        return self.text[:self.text.find(self.trailing_comment) - 1].strip()


SEPARATORS = ("---",)   # rosidl_adapter's service and action request/response separator


def parse_line(package: str, name: str, text: str) -> InterfaceLine:
    from rosidl_adapter.parser import parse_message_string
    if text in SEPARATORS:
        return InterfaceLine(text)
    try:
        spec = parse_message_string(pkg_name=package, msg_name=name, message_string=text)
    except Exception as error:  # rosidl_adapter raises several types for a bad line
        raise CliError(f"{package}/{name}: cannot parse '{text}': {str(error).splitlines()[0]}") from None
    line = InterfaceLine(text, is_comment=bool(spec.annotations.get("comment")))
    item = spec.fields[0] if spec.fields else (spec.constants[0] if spec.constants else None)
    if item is not None:
        line.is_comment = False
        comments = item.annotations.get("comment")
        line.trailing_comment = comments[0] if comments else None
    if spec.fields and "/" in str(spec.fields[0].type):
        type_text = str(spec.fields[0].type)
        if spec.fields[0].type.is_array:
            type_text = type_text[:type_text.find("[")]
        line.nested_type = type_text.replace("/", "/msg/")
    return line


def interface_lines(name: str) -> Iterator[InterfaceLine]:
    parts = name.split("/")
    if len(parts) != 3:
        raise CliError(f"Invalid name '{name}'. Expected three parts separated by '/'")
    with open(interface_path(name), encoding="utf-8") as stream:
        for text in stream:
            yield parse_line(parts[0], parts[2], text.rstrip())


def show_lines(name: str, comments: bool = True, nested_comments: bool = False, indent: int = 0) -> Iterator[str]:
    """ros2interface's `show` text: the file's lines, each nested message type expanded under its field, one tab
    deeper; comments and blank lines kept at the top level only (nested too with nested_comments)."""
    for line in interface_lines(name):
        text = line.text
        if comments:
            yield "\t" * indent + text if text else ""
        elif text and not line.is_comment:
            text = line.without_comment()
            if text:
                yield "\t" * indent + text
        if line.nested_type:
            yield from show_lines(line.nested_type, nested_comments, nested_comments, indent + 1)
