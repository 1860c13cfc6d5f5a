"""One reader for quartercar's YAML files (scenarios, studies, ROS params files) that keeps their lines.

The file is composed by PyYAML's SafeLoader, whose nodes carry their start marks, and built into plain
dicts, lists and scalars by SafeLoader's own constructors. The line of every value and of every mapping
key is kept by its path (a tuple of mapping keys and list indices), so a check made later on the plain
data can still report `FILE:LINE: message` for the key or value it refuses:

    document = read_yaml("scenario.yaml")
    if not isinstance(document.get(("set", "kp")), float):
        document.fail(("set", "kp"), "set.kp must be a number")

No rclpy import: the command line and the nodes' start-up checks both use it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import NoReturn

import yaml
from yaml.constructor import ConstructorError

MAPPING_TAG = "tag:yaml.org,2002:map"
SEQUENCE_TAG = "tag:yaml.org,2002:seq"


class YamlFileError(ValueError):
    """A YAML file that cannot be read, is malformed, or fails a check: `FILE:LINE: what is wrong`
    (`FILE: what is wrong` when no line applies)."""


@dataclass(frozen=True)
class YamlFile:
    """A YAML file's content as plain Python data, with the line of each value and each mapping key.

    Attributes
    ----------
    path : str
        The file's name as given; it starts every error message.
    data : object
        The document: dicts, lists and SafeLoader's scalars; None for an empty file.
    value_lines, key_lines : dict[tuple, int]
        1-based line where the value at a path starts, and where the mapping key ending a path is.
    error : type[Exception]
        The exception `fail` raises, called with the message.
    """

    path: str
    data: object
    value_lines: dict[tuple, int] = field(repr=False)
    key_lines: dict[tuple, int] = field(repr=False)
    error: type[Exception] = YamlFileError

    def get(self, path: tuple = ()):
        """The value at path (mapping keys and list indices from the top); KeyError or IndexError if absent."""
        value = self.data
        for step in path:
            value = value[step]
        return value

    def line(self, path: tuple = ()) -> int:
        """Line where the value at path starts: for a path not in the file, the nearest enclosing value's;
        1 for an empty file."""
        while path and path not in self.value_lines:
            path = path[:-1]
        return self.value_lines.get(path, 1)

    def key_line(self, path: tuple) -> int:
        """Line of the mapping key that ends path; a list item's (or an absent key's) value line otherwise."""
        return self.key_lines[path] if path in self.key_lines else self.line(path)

    def where(self, path: tuple = (), at_key: bool = False) -> str:
        """`FILE:LINE` of the value at path, or of its key with at_key."""
        return f"{self.path}:{self.key_line(path) if at_key else self.line(path)}"

    def fail(self, path: tuple, message: str, at_key: bool = False) -> NoReturn:
        """Raise `error("FILE:LINE: message")` for the value at path, or for its key with at_key."""
        raise self.error(f"{self.where(path, at_key)}: {message}")


def read_yaml(path: str, error: type[Exception] = YamlFileError) -> YamlFile:
    """Read one YAML document with the lines of its values and keys.

    Parameters
    ----------
    path : str
        The file to read (UTF-8).
    error : type[Exception]
        Raised, with a one-line message, for an unreadable file or malformed YAML here and by
        `YamlFile.fail` later.

    Returns
    -------
    YamlFile

    Raises
    ------
    error
        `FILE: cannot read: REASON`; `FILE:LINE: malformed YAML: PROBLEM` for a syntax error, an unknown
        tag, a character YAML does not allow, a duplicate or unhashable mapping key, a recursive alias or
        a second document.
    """
    try:
        with open(path, encoding="utf-8") as stream:
            text = stream.read()
    except OSError as failure:
        raise error(f"{path}: cannot read: {failure.strerror or failure}") from None
    except UnicodeDecodeError as failure:
        raise error(f"{path}: cannot read: not UTF-8 text (byte {failure.start})") from None
    value_lines: dict[tuple, int] = {}
    key_lines: dict[tuple, int] = {}
    try:
        data = _load(text, value_lines, key_lines)
    except yaml.MarkedYAMLError as failure:
        mark = failure.problem_mark or failure.context_mark
        problem = failure.problem or failure.context or str(failure).splitlines()[0]
        where = f"{path}:{mark.line + 1}" if mark is not None else path
        raise error(f"{where}: malformed YAML: {problem}") from None
    except yaml.reader.ReaderError as failure:  # a forbidden character: a position in the text, not a mark
        line = text.count("\n", 0, failure.position) + 1
        raise error(f"{path}:{line}: malformed YAML: {str(failure).splitlines()[0]}") from None
    return YamlFile(path, data, value_lines, key_lines, error)


def _load(text: str, value_lines: dict, key_lines: dict):
    """The one document of text as plain data (None if empty), filling in the lines."""
    loader = yaml.SafeLoader(text)  # checks the characters first: a ReaderError
    try:
        loader.get_event()  # the stream's start
        root = None if loader.check_event(yaml.StreamEndEvent) else loader.compose_document()
        if not loader.check_event(yaml.StreamEndEvent):
            raise ConstructorError(None, None, "a second document starts here; a file holds one",
                                   loader.get_event().start_mark)
        return None if root is None else _build(loader, root, (), value_lines, key_lines, set())
    finally:
        loader.dispose()


def _build(loader: yaml.SafeLoader, node: yaml.Node, path: tuple, value_lines: dict, key_lines: dict,
           open_nodes: set[int]):
    """node as plain data, recording the lines under path. Plain mappings and lists are walked here (their
    items' lines are wanted); everything else, tagged collections included, goes to SafeLoader's constructors."""
    value_lines[path] = node.start_mark.line + 1
    walked = (isinstance(node, yaml.MappingNode) and node.tag == MAPPING_TAG
              or isinstance(node, yaml.SequenceNode) and node.tag == SEQUENCE_TAG)
    if not walked:
        return loader.construct_object(node, deep=True)
    if id(node) in open_nodes:
        raise ConstructorError(None, None, "recursive alias (a collection that contains itself)", node.start_mark)
    open_nodes.add(id(node))
    try:
        if isinstance(node, yaml.SequenceNode):
            return [_build(loader, item, (*path, index), value_lines, key_lines, open_nodes)
                    for index, item in enumerate(node.value)]
        own_keys = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = _key(loader, node, key_node)
            if key in own_keys:
                raise ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
            own_keys.add(key)
        loader.flatten_mapping(node)  # `<<: *anchor` merges; a key of this mapping overrides a merged one
        out = {}
        for key_node, value_node in node.value:
            key = _key(loader, node, key_node)
            key_lines[(*path, key)] = key_node.start_mark.line + 1
            out[key] = _build(loader, value_node, (*path, key), value_lines, key_lines, open_nodes)
        return out
    finally:
        open_nodes.discard(id(node))


def _key(loader: yaml.SafeLoader, mapping: yaml.MappingNode, key_node: yaml.Node):
    key = loader.construct_object(key_node, deep=True)
    try:
        hash(key)
    except TypeError:
        raise ConstructorError("while constructing a mapping", mapping.start_mark, "found unhashable key",
                               key_node.start_mark) from None
    return key
