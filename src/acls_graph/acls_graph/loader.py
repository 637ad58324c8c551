"""The one loader of every file the tools read: scenarios, campaign specs, params files, metadata.yaml, campaign.json.

A file given by a user is refused, with its path and a reason, before any of it
is trusted: not a regular file (a FIFO would block the read forever, /dev/zero
would fill the memory), larger than a cap, not UTF-8, not valid YAML or JSON,
or YAML that uses an alias (an alias "bomb" of a few hundred bytes expands to
gigabytes; no file of ours needs one). Numbers are read as YAML 1.2 reads them,
so `1e-3` is the float 0.001 (YAML 1.1, PyYAML's default, reads it as a string).
Every failure is a `LoadError` (a ValueError) whose message starts with the path.
"""
from __future__ import annotations

import json
import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml

YAML_MAX_BYTES = 4 * 2**20          # the largest file of ours is a few kB; a params file of a big graph 100 kB
JSON_MAX_BYTES = 64 * 2**20         # campaign.json grows with its batches: about 200 bytes each


class LoadError(ValueError):
    """A file that cannot be read as what it should be; the message starts with the file's path."""

    def __init__(self, path: str | Path, message: str):
        super().__init__(f"{path}: {message}")
        self.path = Path(path)


class _NoAliasLoader(yaml.SafeLoader):
    """PyYAML's safe loader without aliases and with YAML 1.2's floats."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(None, None, f"alias *{event.anchor} refused (aliases are not "
                                                          "allowed in acls files: write the value out)",
                                              event.start_mark)
        return super().compose_node(parent, index)


# YAML 1.2's core schema float (`1e-3`, `.5`, `-1.0E+10`, `.inf`, `.nan`); PyYAML's 1.1 one needs a dot and a
# signed exponent. The resolver is consulted by the first character of a plain scalar.
_FLOAT_12 = re.compile(r"""^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?
                          |[-+]?\.(?:inf|Inf|INF)
                          |\.(?:nan|NaN|NAN))$""", re.X)
_INT_12 = re.compile(r"^[-+]?[0-9]+$")
_NoAliasLoader.yaml_implicit_resolvers = {
    key: [(tag, regexp) for tag, regexp in resolvers if tag != "tag:yaml.org,2002:float"]
    for key, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_NoAliasLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))


def _float_12(loader: yaml.SafeLoader, node: yaml.Node) -> float | int:
    text = loader.construct_scalar(node)
    if _INT_12.match(text):         # an int the int resolver left (none today): keep it exact
        return int(text)
    return float(text.replace("_", "").lower().replace(".inf", "inf").replace(".nan", "nan"))


_NoAliasLoader.add_constructor("tag:yaml.org,2002:float", _float_12)


def read_text(path: str | Path, what: str, max_bytes: int = YAML_MAX_BYTES) -> str:
    """The UTF-8 text of a regular file of at most `max_bytes`; LoadError naming the file otherwise."""
    path = Path(path)
    try:
        # O_NONBLOCK: opening a FIFO that nobody writes must not block; it is then refused by its fstat
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as failure:
        raise LoadError(path, f"cannot read {what} ({failure.strerror})") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise LoadError(path, f"is a directory; {what} must be a regular file")
        if not stat.S_ISREG(info.st_mode):
            raise LoadError(path, f"is not a regular file (a pipe, device or socket); {what} must be one")
        if info.st_size > max_bytes:
            raise LoadError(path, f"{info.st_size} bytes; {what} may be at most {max_bytes} bytes")
        with os.fdopen(fd, "rb", closefd=False) as stream:
            data = stream.read(max_bytes + 1)
    except OSError as failure:
        raise LoadError(path, f"cannot read {what} ({failure.strerror})") from None
    finally:
        os.close(fd)
    if len(data) > max_bytes:       # grew while read
        raise LoadError(path, f"more than {max_bytes} bytes; {what} may be at most {max_bytes} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as failure:
        line = data[:failure.start].count(b"\n") + 1
        raise LoadError(path, f"not UTF-8 text (byte 0x{data[failure.start]:02x} at line {line}); save it as "
                              "UTF-8") from None


def parse_yaml(text: str, source: str | Path, what: str = "YAML") -> Any:
    """YAML text (a file's, or a message's) parsed safely; LoadError naming `source` when it is not valid."""
    try:
        return yaml.load(text, Loader=_NoAliasLoader)  # noqa: S506 -- a SafeLoader subclass
    except yaml.YAMLError as failure:
        mark = getattr(failure, "problem_mark", None)
        problem = getattr(failure, "problem", None)
        if mark is not None and problem:
            detail = f"line {mark.line + 1}, column {mark.column + 1}: {problem}"
        else:
            detail = " ".join(str(failure).split())
        raise LoadError(source, f"not valid YAML ({detail[:300]})") from None
    except (RecursionError, OverflowError, ValueError) as failure:
        raise LoadError(source, f"not valid YAML ({type(failure).__name__})") from None


def load_yaml(path: str | Path, what: str = "YAML file", max_bytes: int = YAML_MAX_BYTES) -> Any:
    """A YAML file's content (None for an empty file); LoadError naming the file."""
    return parse_yaml(read_text(path, what, max_bytes), path, what)


def load_json(path: str | Path, what: str = "JSON file", max_bytes: int = JSON_MAX_BYTES) -> Any:
    """A JSON file's content; LoadError naming the file (NaN and infinities refused: ours never holds them)."""
    text = read_text(path, what, max_bytes)

    def constant(name: str) -> Any:
        raise ValueError(f"{name} is not JSON")

    try:
        return json.loads(text, parse_constant=constant)
    except json.JSONDecodeError as failure:
        raise LoadError(path, f"damaged {what}: not valid JSON ({failure.msg} at line {failure.lineno})") from None
    except (ValueError, RecursionError) as failure:
        raise LoadError(path, f"damaged {what}: {failure}") from None
