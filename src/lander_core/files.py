"""Where the project's data files live, how a name or a path resolves to one, how one is read.

Reading is bounded, so no file can take a process down or hold it for long; each limit is checked
before the work it guards and breaking one is a :class:`~lander_core.validate.ConfigError` naming
the file:

* :data:`MAX_FILE_BYTES`: a data file is at most 1 MiB (the shipped ones are a few kB);
* the text must be UTF-8;
* :data:`MAX_YAML_DEPTH`: mappings and lists nest at most 32 levels;
* :data:`MAX_YAML_NODES`: the document, its aliases expanded, holds at most 100,000 values (an
  alias is a reference, so a few hundred bytes of aliases to aliases can stand for a billion
  values that a reader walking the data would visit one by one);
* a document of one mapping at the top.

Numbers follow YAML 1.2 where PyYAML (YAML 1.1) reads a string: ``1e9``, ``1.0e9`` and ``2E-3``
are the floats they look like (YAML 1.1 needs a dot and a signed exponent, ``1.0e+9``).
"""

from __future__ import annotations

import functools
import os
import re
from pathlib import Path
from typing import Any

import yaml

from lander_core.validate import ConfigError

#: The repository's ``config/`` folder (the project is installed in editable mode).
CONFIG_DIR = Path(__file__).resolve().parents[2] / "config"

#: Extra folders searched first, separated by ``os.pathsep``.
CONFIG_PATH_ENV = "LANDER_CONFIG_PATH"

#: Largest data file read, in bytes.
MAX_FILE_BYTES = 1 << 20

#: Deepest nesting of mappings and lists in a data file.
MAX_YAML_DEPTH = 32

#: Most values (scalars, lists and mappings, each alias counted at its full size) in a data file.
MAX_YAML_NODES = 100_000

#: Longest name or path :func:`resolve` looks up, in characters.
MAX_NAME_CHARS = 1024

#: Longest YAML parser message quoted in an error, in characters.
_MAX_PARSER_MESSAGE_CHARS = 400

#: A float with an exponent that YAML 1.1 reads as a string: ``1e9``, ``1.5E-3``, ``.5e2``.
_EXPONENT_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader with YAML 1.2 exponent floats and a nesting-depth limit."""

    def __init__(self, stream) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                raise ConfigError(f"nested deeper than {MAX_YAML_DEPTH} levels")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


_BoundedLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", _EXPONENT_FLOAT, list("-+0123456789.")
)


def _expanded_size(root: yaml.Node) -> int:
    """Values in the document under ``root`` with every alias expanded; raises ConfigError for a
    recursive alias or beyond :data:`MAX_YAML_NODES`. A shared node is sized once."""
    sizes: dict[int, int] = {}
    open_nodes: set[int] = set()

    def size(node: yaml.Node) -> int:
        key = id(node)
        if key in sizes:
            return sizes[key]
        if key in open_nodes:
            raise ConfigError("an alias refers to a node that contains it (recursive alias)")
        open_nodes.add(key)
        total = 1
        if isinstance(node, yaml.SequenceNode):
            children = node.value
        elif isinstance(node, yaml.MappingNode):
            children = [item for pair in node.value for item in pair]
        else:
            children = []
        for child in children:
            total += size(child)
            if total > MAX_YAML_NODES:
                raise ConfigError(
                    f"holds more than {MAX_YAML_NODES} values with its aliases expanded"
                )
        open_nodes.discard(key)
        sizes[key] = total
        return total

    return size(root)


def parse_yaml(text: str, where: str = "document") -> Any:
    """The data of one YAML document within the limits of the module docstring.

    Raises :class:`ConfigError` starting with ``where`` for invalid YAML or a broken limit.
    """
    loader = None
    try:
        loader = _BoundedLoader(text)  # checks the characters first: a NUL is a YAMLError
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node)
        return loader.construct_document(node)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    except yaml.YAMLError as exc:
        message = str(exc)
        if len(message) > _MAX_PARSER_MESSAGE_CHARS:
            message = message[: _MAX_PARSER_MESSAGE_CHARS - 3] + "..."
        raise ConfigError(f"{where}: not valid YAML: {message}") from None
    except (ValueError, OverflowError, TypeError, RecursionError) as exc:
        # a scalar the constructors cannot convert (an integer of more than 4300 digits)
        raise ConfigError(f"{where}: not valid YAML: {type(exc).__name__}: {exc}") from None
    finally:
        if loader is not None:
            loader.dispose()


def search_dirs(kind: str) -> list[Path]:
    """Folders searched for a ``kind`` ("profiles", "scenarios", "winds", "nodes")."""
    extra = [Path(p) / kind for p in os.environ.get(CONFIG_PATH_ENV, "").split(os.pathsep) if p]
    return [*extra, CONFIG_DIR / kind]


def available(kind: str) -> list[str]:
    """Names of the shipped files of a kind, sorted."""
    names: set[str] = set()
    for folder in search_dirs(kind):
        if folder.is_dir():
            names.update(p.stem for p in folder.glob("*.yaml"))
    return sorted(names)


def resolve(name_or_path: str | os.PathLike[str], kind: str) -> Path:
    """A path to an existing YAML file, or a shipped name such as ``paper`` or ``table2-6``."""
    label = kind[:-1] if kind.endswith("s") else kind
    try:
        text = os.fspath(name_or_path)
    except TypeError:
        text = None
    if not isinstance(text, str) or not text or "\0" in text or len(text) > MAX_NAME_CHARS:
        raise ConfigError(
            f"{label}: not a usable name or path (empty, a NUL character, or longer than "
            f"{MAX_NAME_CHARS} characters)"
        )
    candidate = Path(text)
    try:
        if candidate.suffix in {".yaml", ".yml"} or candidate.is_file():
            if not candidate.is_file():
                raise ConfigError(f"{label} file not found: {candidate}")
            return candidate
        for folder in search_dirs(kind):
            path = folder / f"{text}.yaml"
            if path.is_file():
                return path
    except OSError as exc:  # a name the file system refuses (too long a component, ...)
        raise ConfigError(f"{label} {text!r}: {exc.strerror or exc}") from None
    raise ConfigError(f"unknown {label} {text!r}; known: {', '.join(available(kind)) or 'none'}")


def node_parameters(name_or_path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``ros__parameters`` of a node parameter file (``/**: ros__parameters:`` layout).

    These files are the one home of the nodes' defaults: the config dataclasses of the cores take
    a value left out from here. The file is read again only when it changes.
    """
    path = resolve(name_or_path, "nodes")
    return dict(_node_parameters(path.resolve(), path.stat().st_mtime_ns))


@functools.lru_cache(maxsize=32)
def _node_parameters(path: Path, _mtime_ns: int) -> dict[str, Any]:
    data = load_yaml(path)
    try:
        params = next(iter(data.values()))["ros__parameters"]
    except (StopIteration, KeyError, TypeError) as exc:
        raise ConfigError(f"{path}: expected '/**: ros__parameters: {{...}}'") from exc
    if not isinstance(params, dict):
        raise ConfigError(f"{path}: ros__parameters must be a mapping")
    return params


def read_text(path: Path) -> str:
    """The UTF-8 text of a data file of at most :data:`MAX_FILE_BYTES`; raises ConfigError."""
    try:
        with Path(path).open("rb") as stream:
            raw = stream.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot be read: {exc.strerror or exc}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ConfigError(f"{path}: larger than the limit of {MAX_FILE_BYTES} bytes")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})"
        ) from None


def load_yaml(path: Path) -> dict[str, Any]:
    """The top-level mapping of a data file, read within the limits of the module docstring."""
    data = parse_yaml(read_text(path), str(path))
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    return data
