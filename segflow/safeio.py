"""Safe reading of user-written YAML and JSON (case descriptions, campaign configs, tables).

Every failure is an :class:`InputError` naming the file and, where the parser knows it, the
line and column; nothing the user can type gives a traceback:

* size limit (:data:`MAX_BYTES`) checked before parsing; the text must be UTF-8;
* YAML through PyYAML's ``SafeLoader`` (no ``!!python`` tags or other object construction),
  with YAML 1.2 numbers: ``2e4`` and ``1e-3`` are floats (YAML 1.1 needs a dot, ``2.0e4``, and
  reads ``2e4`` as a string), ``.inf``/``.nan`` stay floats for the schema to refuse by name;
* at most :data:`MAX_ALIASES` alias references (``*name``), and at most :data:`MAX_NODES`
  values once every alias is expanded (counted on the node graph, without expanding it), so a
  "billion laughs" document (aliases of aliases) is refused before anything walks it;
* nesting at most :data:`MAX_DEPTH` levels deep (no ``RecursionError``);
* duplicate mapping keys refused (PyYAML and ``json`` silently keep the last one);
* JSON's non-standard ``NaN``/``Infinity`` refused.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import yaml

MAX_BYTES = 4 * 1024 * 1024
MAX_ALIASES = 100
MAX_NODES = 200_000
MAX_DEPTH = 40


class InputError(ValueError):
    """A file that cannot be read as the YAML or JSON it should be (file and line named)."""


# YAML 1.2 core-schema floats, which YAML 1.1 (PyYAML) reads as strings when they lack a dot
_FLOAT_12 = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)?
        |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
    re.X,
)


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats, alias/node/depth limits and duplicate-key refusal."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._aliases = 0
        self._nodes = 0
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                mark = self.peek_event().start_mark
                raise yaml.YAMLError(
                    f"more than {MAX_ALIASES} alias references ('*name') at line "
                    f"{mark.line + 1}: refused (a document that expands aliases of aliases "
                    "can exhaust memory)")
        self._nodes += 1
        if self._nodes > MAX_NODES:
            raise yaml.YAMLError(f"more than {MAX_NODES} YAML nodes: refused")
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise yaml.YAMLError(
                    f"nesting deeper than {MAX_DEPTH} levels at line {mark.line + 1}: refused")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_document(self, node: Any) -> Any:
        memo: dict[int, int] = {}

        def expanded(n: Any) -> int:  # size once every alias is expanded (memoised per node)
            key = id(n)
            if key not in memo:
                memo[key] = 0  # cycles (recursive aliases) count once
                if isinstance(n, yaml.MappingNode):
                    size = 1 + sum(expanded(k) + expanded(v) for k, v in n.value)
                elif isinstance(n, yaml.SequenceNode):
                    size = 1 + sum(expanded(v) for v in n.value)
                else:
                    size = 1
                memo[key] = size
            return memo[key]

        total = expanded(node)
        if total > MAX_NODES:
            raise yaml.YAMLError(
                f"the document expands to {total} values (aliases of aliases); at most "
                f"{MAX_NODES} allowed: refused")
        return super().construct_document(node)

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                raise yaml.constructor.ConstructorError(
                    None, None, "a mapping key must be a plain value", key_node.start_mark
                ) from None
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None,
                    f"duplicate key {key!r} (first at line {seen[key]})", key_node.start_mark)
            seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


# integers stay integers (the int resolver is tried first for plain digits); only the float
# resolver is widened, for the first characters a YAML 1.2 float may start with. The table is
# copied first: SafeLoader's own must stay as it is.
_Loader.yaml_implicit_resolvers = {
    k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
for _first in list("-+0123456789."):
    _Loader.yaml_implicit_resolvers[_first] = [
        (tag, rx) for tag, rx in _Loader.yaml_implicit_resolvers.get(_first, [])
        if tag != "tag:yaml.org,2002:float"
    ] + [("tag:yaml.org,2002:float", _FLOAT_12)]
    # keep ints ahead of floats
    _Loader.yaml_implicit_resolvers[_first].sort(key=lambda tr: tr[0] != "tag:yaml.org,2002:int")


def _read_text(path: Path, what: str) -> str:
    if not path.exists():
        raise InputError(f"{what} {str(path)!r} does not exist")
    if not path.is_file():
        raise InputError(f"{what} {str(path)!r} is not a file")
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise InputError(f"{what} {str(path)!r} is {size} bytes; at most {MAX_BYTES} allowed")
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{what} {str(path)!r} cannot be read: {exc.strerror}") from None
    return decode(raw, str(path), what)


def decode(raw: bytes, where: str, what: str = "file") -> str:
    """UTF-8 text of ``raw`` or an :class:`InputError` naming the offset of the first bad byte."""
    if b"\x00" in raw:
        raise InputError(f"{what} {where!r} is binary (holds NUL bytes), not text")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise InputError(f"{what} {where!r}: line {line}: not UTF-8 text "
                         f"(byte {raw[exc.start]:#04x} at offset {exc.start})") from None
    return text.removeprefix("\ufeff")


def loads_yaml(text: str, where: str = "<string>") -> Any:
    """Parse YAML text safely (see the module docstring); errors name ``where`` and the line."""
    if len(text) > MAX_BYTES:
        raise InputError(f"{where}: {len(text)} characters; at most {MAX_BYTES} allowed")
    loader = _Loader(text)
    try:
        return loader.get_single_data()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        at = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        msg = " ".join(str(p) for p in (exc.context, exc.problem) if p)
        if "could not determine a constructor" in msg:
            msg += " (only plain YAML data is accepted: no tags that construct objects)"
        raise InputError(f"{where}: {at}invalid YAML: {msg}") from None
    except yaml.YAMLError as exc:
        raise InputError(f"{where}: invalid YAML: {exc}") from None
    except RecursionError:
        raise InputError(f"{where}: nesting too deep (at most {MAX_DEPTH} levels)") from None
    finally:
        loader.dispose()


def _no_constant(name: str) -> Any:
    raise ValueError(f"non-finite number {name} is not allowed")


def _unique_pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {k!r}")
        out[k] = v
    return out


def loads_json(text: str, where: str = "<string>") -> Any:
    """Parse JSON text strictly: no NaN/Infinity, no duplicate keys, bounded nesting."""
    depth = max_depth = 0
    in_str = esc = False
    for ch in text:  # bracket depth outside strings, before the recursive parser runs
        if in_str:
            esc = (not esc) and ch == "\\"
            if ch == '"' and not esc:
                in_str = False
            continue
        if ch == '"':
            in_str, esc = True, False
        elif ch in "[{":
            depth += 1
            max_depth = max(max_depth, depth)
        elif ch in "]}":
            depth -= 1
    if max_depth > MAX_DEPTH:
        raise InputError(f"{where}: nesting deeper than {MAX_DEPTH} levels: refused")
    try:
        return json.loads(text, parse_constant=_no_constant, object_pairs_hook=_unique_pairs)
    except json.JSONDecodeError as exc:
        raise InputError(f"{where}: line {exc.lineno}, column {exc.colno}: invalid JSON: "
                         f"{exc.msg}") from None
    except ValueError as exc:
        raise InputError(f"{where}: invalid JSON: {exc}") from None
    except RecursionError:
        raise InputError(f"{where}: nesting too deep (at most {MAX_DEPTH} levels)") from None


def load_file(path: str | Path, what: str = "file") -> Any:
    """Parse a ``.json`` file as JSON and anything else as YAML, safely."""
    path = Path(path)
    text = _read_text(path, what)
    if path.suffix.lower() == ".json":
        return loads_json(text, str(path))
    return loads_yaml(text, str(path))


__all__ = ["InputError", "decode", "load_file", "loads_json", "loads_yaml"]
