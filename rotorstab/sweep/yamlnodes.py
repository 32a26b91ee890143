"""Strict reading of composed YAML nodes: plain-data tags, bounded aliases, line numbers.

:class:`NodeReader` is the node half of :class:`~rotorstab.sweep.casefile.CaseParser`
(and so of the blade-file and ``expect:`` readers, which use that parser): it composes
a document without constructing anything, refuses every tag but plain data, expands
aliases with a bound on the values they may stand for and on their nesting (an alias
bomb is refused at little cost), and raises :class:`~rotorstab.sweep.case.CaseError`
naming the file, line and key.
"""

from __future__ import annotations

import re
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from rotorstab.sweep.case import NUMBER_TEXT, CaseError, node_line

__all__ = ["NodeReader"]

#: Most values one option may expand to through YAML aliases ("billion laughs").
_MAX_VALUES = 10_000

_YAML_TAG = "tag:yaml.org,2002:"
_MAP_TAG = _YAML_TAG + "map"
_SEQ_TAG = _YAML_TAG + "seq"
#: The only tags a case file may use (explicitly or implicitly): plain data.
_SCALAR_TAGS = frozenset(_YAML_TAG + t for t in ("str", "int", "float", "bool", "null"))
_SAFE_TAGS = _SCALAR_TAGS | {_MAP_TAG, _SEQ_TAG}
# YAML 1.1 reads 1e-9 (no dot) as a string; such strings are accepted as numbers.
_OCTAL_TEXT = re.compile(r"^[-+]?0[\d_]+$")


def _key_text(name: object) -> str:
    """A key for a message: as written when it is a plain word, else its repr."""
    text = str(name)
    return text if re.fullmatch(r"[\w.+-]+", text) else repr(name)


class NodeReader:
    """Reads composed YAML nodes of one source, so every error knows its line."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.constructor = yaml.constructor.SafeConstructor()

    def fail(self, node: Node | None, key: str | None, problem: str, allowed: str | None = None):
        """Raise the one-line CaseError of ``problem`` at ``node``'s line and ``key``."""
        raise CaseError(self.source, node_line(node), key, problem, allowed)

    def compose(self, text: str) -> Node | None:
        """The single YAML document of ``text`` as nodes (None when empty)."""
        loader = None
        try:
            # The reader checks the characters already when it is created.
            loader = yaml.SafeLoader(text)
            return loader.get_single_node()
        except yaml.reader.ReaderError as exc:
            line = text.count("\n", 0, max(exc.position, 0)) + 1
            char = f"#x{exc.character:04x}" if isinstance(exc.character, int) else "a byte"
            raise CaseError(
                self.source,
                line,
                "YAML",
                f"character {char} is not allowed in YAML ({exc.reason})",
                "printable text (tabs and line breaks included)",
            ) from None
        except RecursionError:
            raise CaseError(
                self.source, None, "YAML", "nested too deeply", "a few levels of nesting"
            ) from None
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            line = mark.line + 1 if mark is not None else None
            problem = " ".join(p for p in (exc.context, exc.problem) if p)
            raise CaseError(
                self.source,
                line,
                "YAML",
                f"syntax error: {problem}",
                "valid YAML (a mapping of case keys)",
            ) from None
        except yaml.YAMLError as exc:
            raise CaseError(
                self.source, None, "YAML", f"syntax error: {exc}", "valid YAML"
            ) from None
        finally:
            if loader is not None:
                loader.dispose()

    def check_tag(self, node: Node, key: str) -> None:
        """Refuse any tag but plain data (e.g. ``!!python/object``, ``!!binary``).

        The tag must also fit the node: ``!!map`` a mapping, ``!!seq`` a list, the
        others a single value (``!!map [1]`` is refused, not read as a list).
        """
        tag = node.tag.replace(_YAML_TAG, "!!")
        if node.tag not in _SAFE_TAGS:
            self.fail(
                node,
                key,
                f"YAML tag {tag!r} is not allowed",
                "plain YAML values (numbers, strings, booleans, lists, mappings)",
            )
        if isinstance(node, MappingNode):
            fits = node.tag == _MAP_TAG
        elif isinstance(node, SequenceNode):
            fits = node.tag == _SEQ_TAG
        else:
            fits = node.tag in _SCALAR_TAGS
        if not fits:
            kind = {MappingNode: "a mapping", SequenceNode: "a list"}.get(type(node), "a value")
            self.fail(
                node,
                key,
                f"YAML tag {tag!r} does not fit {kind}",
                "!!map on mappings, !!seq on lists, !!str/!!int/!!float/!!bool/!!null on values",
            )
        if (
            key.startswith(("parameters", "solver", "expect"))  # numbers; a name may be "017"
            and isinstance(node, ScalarNode)
            and node.style is None
            and node.tag in (_YAML_TAG + "int", _YAML_TAG + "float")
            and (
                not NUMBER_TEXT.match(node.value)
                or (node.tag == _YAML_TAG + "int" and _OCTAL_TEXT.match(node.value))
            )
            and node.value.lower().lstrip("+-") not in (".inf", ".nan")
        ):
            # YAML 1.1 reads 1:30 as 90 (base 60), 0x10 as 16 and 017 as 15: surely
            # not meant.
            try:
                value = self._construct(node)
            except _CONSTRUCT_ERRORS:
                return  # an explicit tag on text it cannot convert: refused later
            self.fail(
                node, key, f"{node.value!r} would be read as {value!r} (YAML 1.1)",
                "numbers written in decimal, e.g. 1.5 or 2e-3",
            )  # fmt: skip

    def scalar(self, node: Node, key: str) -> Any:
        """The Python value of a scalar node, by the safe constructor only."""
        self.check_tag(node, key)
        if not isinstance(node, ScalarNode):
            self.fail(
                node,
                key,
                "expected a single value, got a "
                + ("mapping" if isinstance(node, MappingNode) else "list"),
                "a number or a word",
            )
        return self.construct(node, key)

    def construct(self, node: Node, key: str) -> Any:
        """Plain data of a value (safe tags only, aliases bounded in size and depth)."""
        for sub in _walk(node):
            self.check_tag(sub, key)
        try:
            size = _expanded_size(node)
        except _TooDeepError:
            self.fail(
                node, key, "nested too deeply", f"at most {_MAX_DEPTH} levels of lists/mappings"
            )
        if size is None:
            self.fail(node, key, "a YAML alias refers to its own value", "plain, finite values")
        if size > _MAX_VALUES:
            self.fail(
                node,
                key,
                f"expands to more than {_MAX_VALUES} values (YAML aliases)",
                f"at most {_MAX_VALUES} values",
            )
        try:
            return self._construct(node, deep=True)
        except yaml.constructor.ConstructorError as exc:
            self.fail(
                node,
                key,
                f"YAML value cannot be read ({exc.problem})",
                "plain YAML values (numbers, strings, lists, mappings)",
            )
        except _CONSTRUCT_ERRORS:
            # An explicit tag on text it cannot convert, e.g. ``!!int x``, ``!!bool 2``.
            tag = node.tag.replace(_YAML_TAG, "!!")
            value = node.value if isinstance(node, ScalarNode) else "..."
            self.fail(
                node,
                key,
                f"{value!r} is not a valid {tag} value",
                "a value that fits its tag, or no tag",
            )

    def _construct(self, node: Node, deep: bool = False) -> Any:
        try:
            return self.constructor.construct_object(node, deep=deep)
        except _CONSTRUCT_ERRORS:
            # A failed construction leaves the node marked as in progress: the next
            # attempt (the same node is checked, then read) would call it recursive.
            self.constructor = yaml.constructor.SafeConstructor()
            raise

    def mapping(self, node: Node, key: str, allowed_keys: tuple[str, ...] | None) -> dict:
        """``{name: (key_node, value_node)}`` of a mapping node, refusing unknown keys."""
        self.check_tag(node, key or "(top level)")
        if not isinstance(node, MappingNode):
            what = "a list" if isinstance(node, SequenceNode) else "a single value"
            self.fail(
                node,
                key or "(top level)",
                f"expected a mapping, got {what}",
                "a mapping" + (f" with keys {', '.join(allowed_keys)}" if allowed_keys else ""),
            )
        out: dict[str, tuple[Node, Node]] = {}
        for knode, vnode in node.value:
            name = self.construct(knode, key or "(top level)")
            full = f"{key}.{_key_text(name)}" if key else _key_text(name)
            if not isinstance(name, str):
                self.fail(
                    knode,
                    full,
                    f"key {name!r} is not a name",
                    ", ".join(allowed_keys) if allowed_keys else "a name",
                )
            if allowed_keys is not None and name not in allowed_keys:
                self.fail(knode, full, f"unknown key {name!r}", ", ".join(allowed_keys))
            if name in out:
                self.fail(knode, full, f"duplicate key {name!r}", "each key once")
            out[name] = (knode, vnode)
        return out


def _walk(node: Node):
    """The node and every node below it (aliases can make cycles: visit each once)."""
    seen: set[int] = set()
    stack = [node]
    while stack:
        n = stack.pop()
        if id(n) in seen:
            continue
        seen.add(id(n))
        yield n
        if isinstance(n, SequenceNode):
            stack.extend(n.value)
        elif isinstance(n, MappingNode):
            for k, v in n.value:
                stack.extend((k, v))


class _TooDeepError(Exception):
    """Raised by :func:`_expanded_size` for nesting beyond :data:`_MAX_DEPTH`."""


#: What PyYAML's safe constructors raise on text that does not fit an explicit tag:
#: ``!!int x`` ValueError, ``!!float ''`` IndexError, ``!!bool 2`` KeyError, and its own
#: ConstructorError.
_CONSTRUCT_ERRORS = (
    yaml.constructor.ConstructorError, ValueError, TypeError, KeyError, IndexError,
    OverflowError, RecursionError,
)  # fmt: skip

#: Deepest nesting accepted inside one value (options, keys).
_MAX_DEPTH = 50


def _expanded_size(node: Node) -> int | None:
    """Number of nodes ``node`` stands for with every alias expanded; None for a cycle.

    Capped just above :data:`_MAX_VALUES`, so that an alias bomb costs little to refuse.
    Raises :class:`_TooDeepError` beyond :data:`_MAX_DEPTH` levels.
    """
    sizes: dict[int, int] = {}
    active: set[int] = set()
    cap = _MAX_VALUES + 1

    def size(n: Node, depth: int) -> int | None:
        if id(n) in sizes:
            return sizes[id(n)]
        if id(n) in active:
            return None
        if depth > _MAX_DEPTH:
            raise _TooDeepError
        active.add(id(n))
        if isinstance(n, SequenceNode):
            children = list(n.value)
        elif isinstance(n, MappingNode):
            children = [c for pair in n.value for c in pair]
        else:
            children = []
        total = 1
        for child in children:
            s = size(child, depth + 1)
            if s is None:
                return None
            total = min(total + s, cap)
        active.discard(id(n))
        sizes[id(n)] = total
        return total

    return size(node, 0)
