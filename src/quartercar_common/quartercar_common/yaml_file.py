"""One reader for quartercar's YAML files (scenarios, studies, ROS params files) that keeps their lines.

The file is composed by PyYAML's SafeLoader, whose nodes carry their start marks, and built into plain
dicts, lists and scalars by SafeLoader's own constructors. The line of every value and of every mapping
key is kept by its path (a tuple of mapping keys and list indices), so a check made later on the plain
data can still report `FILE:LINE: message` for the key or value it refuses:

    document = read_yaml("scenario.yaml")
    if not isinstance(document.get(("set", "kp")), float):
        document.fail(("set", "kp"), "set.kp must be a number")

Numbers are read as YAML 1.2's core schema reads them: 1e4, 1.0e308, -2E-3, .5, 0x1F, 0o17 and 1_000 are
numbers (YAML 1.1, PyYAML's default, reads the first three as strings and 010 as 8). Booleans and null are
PyYAML's. A hostile file is refused in bounded memory and time: nesting deeper than MAX_DEPTH levels, or more
than MAX_NODES values once every alias is expanded (a "billion laughs"), is a `FILE:LINE:` error; a ROS params
file may hold no alias at all, as rcl refuses them.

No rclpy import: the command line and the nodes' start-up checks both use it.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import NoReturn

import yaml
from yaml.composer import ComposerError
from yaml.constructor import ConstructorError

MAPPING_TAG = "tag:yaml.org,2002:map"
SEQUENCE_TAG = "tag:yaml.org,2002:seq"
INT_TAG = "tag:yaml.org,2002:int"
FLOAT_TAG = "tag:yaml.org,2002:float"
MAX_DEPTH = 100          # nested collections; far beyond any scenario, study or params file
MAX_NODES = 100_000      # values of a document, each alias counted as the values it stands for

_DIGITS = r"[0-9](?:_?[0-9])*"   # digits, with single underscores between them (1_000)
INT_PATTERN = re.compile(rf"^(?:[-+]?{_DIGITS}|0o[0-7](?:_?[0-7])*|0x[0-9a-fA-F](?:_?[0-9a-fA-F])*)$")
FLOAT_PATTERN = re.compile(rf"^(?:[-+]?(?:\.{_DIGITS}|{_DIGITS}(?:\.(?:{_DIGITS})?)?)(?:[eE][-+]?[0-9]+)?"
                           r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$")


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


def read_yaml(path: str, error: type[Exception] = YamlFileError, aliases: bool = True) -> YamlFile:
    """Read one YAML document with the lines of its values and keys.

    Parameters
    ----------
    path : str
        The file to read (UTF-8).
    error : type[Exception]
        Raised, with a one-line message, for an unreadable file or malformed YAML here and by
        `YamlFile.fail` later.
    aliases : bool
        False: an alias (`*name`) is an error (ROS params files: rcl refuses them).

    Returns
    -------
    YamlFile

    Raises
    ------
    error
        `FILE: cannot read: REASON`; `FILE:LINE: malformed YAML: PROBLEM` for a syntax error, an unknown
        tag, a character YAML does not allow, a duplicate or unhashable mapping key, a recursive alias,
        nesting deeper than MAX_DEPTH, more than MAX_NODES values with the aliases expanded, or a second
        document.
    """
    try:
        with open(path, encoding="utf-8") as stream:
            text = stream.read()
    except OSError as failure:
        raise error(f"{path}: cannot read: {failure.strerror or failure}") from None
    except UnicodeDecodeError as failure:
        raise error(f"{path}: cannot read: not UTF-8 text (byte {failure.start})") from None
    return parse_yaml(text, path, error, aliases)


def parse_yaml(text: str, source: str = "<text>", error: type[Exception] = YamlFileError,
               aliases: bool = True) -> YamlFile:
    """read_yaml for a text already in hand; source names it in the messages."""
    value_lines: dict[tuple, int] = {}
    key_lines: dict[tuple, int] = {}
    try:
        data = _load(text, value_lines, key_lines, aliases)
    except yaml.MarkedYAMLError as failure:
        mark = failure.problem_mark or failure.context_mark
        problem = failure.problem or failure.context or str(failure).splitlines()[0]
        where = f"{source}:{mark.line + 1}" if mark is not None else source
        raise error(f"{where}: malformed YAML: {problem}") from None
    except yaml.reader.ReaderError as failure:  # a forbidden character: a position in the text, not a mark
        line = text.count("\n", 0, failure.position) + 1
        raise error(f"{source}:{line}: malformed YAML: {str(failure).splitlines()[0]}") from None
    return YamlFile(source, data, value_lines, key_lines, error)


def load_yaml_text(text: str, source: str = "<text>", error: type[Exception] = YamlFileError):
    """The plain data of one YAML document in text (None if empty): the project's yaml.safe_load."""
    return parse_yaml(text, source, error).data


def _construct_int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> int:
    text = loader.construct_scalar(node).replace("_", "")
    sign, digits = (-1, text[1:]) if text[:1] == "-" else (1, text.lstrip("+"))
    base = {"0x": 16, "0o": 8}.get(digits[:2], 10)
    try:
        return sign * int(digits[2:] if base != 10 else digits, base)
    except ValueError:
        raise ConstructorError(None, None, f"not an integer: {text!r}", node.start_mark) from None


def _construct_float(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> float:
    text = loader.construct_scalar(node).replace("_", "")
    special = text.lower().lstrip("+-")
    if special in (".inf", ".nan"):
        return math.nan if special == ".nan" else -math.inf if text[:1] == "-" else math.inf
    try:
        return float(text)
    except ValueError:
        raise ConstructorError(None, None, f"not a number: {text!r}", node.start_mark) from None


class Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 core-schema numbers, bounded nesting and expansion and, on request, no aliases.

    The composer already shares an anchored node among its aliases; what is bounded is the document's size
    with every alias expanded, as the builder below and every user of the data walk it."""

    yaml_implicit_resolvers = {first: [(tag, pattern) for tag, pattern in resolvers if tag not in (INT_TAG, FLOAT_TAG)]
                               for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
    allow_aliases = True

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0
        self._expanded = 0          # values so far, each alias counted as the values it stands for
        self._sizes: dict[int, int] = {}   # id of a composed node -> its expanded size

    def _count(self, values: int, mark) -> None:
        self._expanded += values
        if self._expanded > MAX_NODES:
            raise ComposerError(None, None, f"more than {MAX_NODES} values once the aliases are expanded", mark)

    def compose_node(self, parent, index):
        mark = self.peek_event().start_mark
        if self.check_event(yaml.AliasEvent):
            if not self.allow_aliases:
                raise ComposerError(None, None, "an alias (*NAME): a ROS params file may hold none (rcl refuses "
                                    "them)", mark)
            node = super().compose_node(parent, index)
            self._count(self._sizes.get(id(node), 1), mark)  # an alias of a collection still open: recursive
            return node
        if self._depth >= MAX_DEPTH:
            raise ComposerError(None, None, f"nested deeper than {MAX_DEPTH} levels", mark)
        before = self._expanded
        self._count(1, mark)
        self._depth += 1
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        self._sizes[id(node)] = self._expanded - before
        return node


Loader.add_implicit_resolver(INT_TAG, INT_PATTERN, list("-+0123456789"))
Loader.add_implicit_resolver(FLOAT_TAG, FLOAT_PATTERN, list("-+0123456789."))
Loader.add_constructor(INT_TAG, _construct_int)
Loader.add_constructor(FLOAT_TAG, _construct_float)


def _load(text: str, value_lines: dict, key_lines: dict, aliases: bool = True):
    """The one document of text as plain data (None if empty), filling in the lines."""
    loader = Loader(text)  # checks the characters first: a ReaderError
    loader.allow_aliases = aliases
    try:
        loader.get_event()  # the stream's start
        root = None if loader.check_event(yaml.StreamEndEvent) else loader.compose_document()
        if not loader.check_event(yaml.StreamEndEvent):
            raise ConstructorError(None, None, "a second document starts here; a file holds one",
                                   loader.get_event().start_mark)
        return None if root is None else _Builder(loader, value_lines, key_lines).build(root, ())
    finally:
        loader.dispose()


class _Builder:
    """Plain data from composed nodes, recording the lines."""

    def __init__(self, loader: Loader, value_lines: dict, key_lines: dict):
        self.loader, self.value_lines, self.key_lines = loader, value_lines, key_lines
        self.open_nodes: set[int] = set()

    def build(self, node: yaml.Node, path: tuple):
        """node as plain data, recording the lines under path. Plain mappings and lists are walked here (their
        items' lines are wanted); everything else, tagged collections included, goes to the constructors."""
        self.value_lines[path] = node.start_mark.line + 1
        walked = (isinstance(node, yaml.MappingNode) and node.tag == MAPPING_TAG
                  or isinstance(node, yaml.SequenceNode) and node.tag == SEQUENCE_TAG)
        if not walked:
            return self.loader.construct_object(node, deep=True)
        if id(node) in self.open_nodes:
            raise ConstructorError(None, None, "recursive alias (a collection that contains itself)",
                                   node.start_mark)
        self.open_nodes.add(id(node))
        try:
            if isinstance(node, yaml.SequenceNode):
                return [self.build(item, (*path, index)) for index, item in enumerate(node.value)]
            return self.build_mapping(node, path)
        finally:
            self.open_nodes.discard(id(node))

    def build_mapping(self, node: yaml.MappingNode, path: tuple) -> dict:
        own_keys = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.key(node, key_node)
            if key in own_keys:
                raise ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
            own_keys.add(key)
        self.loader.flatten_mapping(node)  # `<<: *anchor` merges; a key of this mapping overrides a merged one
        out = {}
        for key_node, value_node in node.value:
            key = self.key(node, key_node)
            self.key_lines[(*path, key)] = key_node.start_mark.line + 1
            out[key] = self.build(value_node, (*path, key))
        return out

    def key(self, mapping: yaml.MappingNode, key_node: yaml.Node):
        key = self.loader.construct_object(key_node, deep=True)
        try:
            hash(key)
        except TypeError:
            raise ConstructorError("while constructing a mapping", mapping.start_mark, "found unhashable key",
                                   key_node.start_mark) from None
        return key
