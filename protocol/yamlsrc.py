"""Load YAML keeping the source line of every node, so errors can name ``file:line``.

PyYAML's composer gives nodes with marks; we turn them into plain Python values (dict, list, str,
int, float, bool, None) plus a side table ``lines[id(value_container), key] -> line``. Duplicate
mapping keys are an error (PyYAML accepts them silently).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import yaml

from .errors import CodebookError


@dataclass
class Located:
    """A plain YAML value with the 1-based line of itself and of each child key/item."""

    value: Any
    line: int
    children: dict[Any, "Located"] = field(default_factory=dict)

    def child(self, key: Any) -> "Located":
        return self.children[key]

    def line_of(self, key: Any) -> int:
        c = self.children.get(key)
        return c.line if c is not None else self.line


def _construct(node: yaml.Node, path: str) -> Located:
    line = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        out: dict[Any, Any] = {}
        children: dict[Any, Located] = {}
        for knode, vnode in node.value:
            key = _construct(knode, path)
            if isinstance(key.value, (dict, list)):
                raise CodebookError(path, key.line, "mapping keys must be scalars")
            if key.value in out:
                raise CodebookError(path, key.line, f"duplicate key {key.value!r}")
            val = _construct(vnode, path)
            out[key.value] = val.value
            children[key.value] = val
        return Located(out, line, children)
    if isinstance(node, yaml.SequenceNode):
        items = [_construct(n, path) for n in node.value]
        return Located([i.value for i in items], line, dict(enumerate(items)))
    loader = yaml.SafeLoader("")
    try:
        value = loader.construct_object(node, deep=True)
    except yaml.YAMLError as exc:
        raise CodebookError(path, line, f"bad scalar: {exc}") from None
    finally:
        loader.dispose()
    return Located(value, line)


def load_located(text: str, path: str) -> Located:
    """Parse one YAML document; raise CodebookError(path, line, ...) on any syntax error."""
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        raise CodebookError(path, line, f"YAML syntax error: {exc.problem or exc}") from None
    except yaml.YAMLError as exc:
        raise CodebookError(path, None, f"YAML error: {exc}") from None
    if node is None:
        raise CodebookError(path, 1, "empty document")
    return _construct(node, path)
