"""Dotted-key overrides of a validated model: dump, change, validate again.

`gains.k1` walks nested tables; a list is indexed by position (`disturbances.0.speed`) or by
the `id` of its items (`disturbances.jet-horizontal.speed`). A key that does not exist is an
error naming it (overrides never add keys), and the changed document is validated by the
model's own rules, so an override cannot produce a scenario the file format would reject.
Works for any pydantic model: scenarios of every kind and the vehicle parameters alike.
"""

from __future__ import annotations

import copy
import re
from typing import Any

_TEMPLATE = re.compile(r"\{([A-Za-z_][A-Za-z0-9_]*)\}")


class OverrideError(ValueError):
    """A dotted key does not name a value of the document."""


def _step(node: Any, part: str, key: str) -> tuple[Any, Any]:
    """(container, index) of `part` inside `node`."""
    if isinstance(node, dict):
        if part not in node:
            have = ", ".join(sorted(map(str, node))) or "none"
            raise OverrideError(f"key {key!r}: no {part!r} here (have: {have})")
        return node, part
    if isinstance(node, list | tuple):
        if part.isdigit():
            if int(part) >= len(node):
                raise OverrideError(f"key {key!r}: index {part} past the {len(node)} items")
            return node, int(part)
        for i, item in enumerate(node):
            if isinstance(item, dict) and item.get("id") == part:
                return node, i
        raise OverrideError(f"key {key!r}: no item with id {part!r}")
    raise OverrideError(f"key {key!r}: {part!r} is inside a value, not a table")


def get_path(doc: dict[str, Any], key: str) -> Any:
    node: Any = doc
    for part in key.split("."):
        container, index = _step(node, part, key)
        node = container[index]
    return node


def set_paths(doc: dict[str, Any], values: dict[str, Any]) -> dict[str, Any]:
    """A deep copy of `doc` with each dotted key set; tuples on the way become lists."""
    out = copy.deepcopy(doc)
    for key, value in values.items():
        node: Any = out
        parts = key.split(".")
        for part in parts[:-1]:
            container, index = _step(node, part, key)
            if isinstance(container[index], tuple):
                container[index] = list(container[index])
            node = container[index]
        container, index = _step(node, parts[-1], key)
        old = container[index]
        if isinstance(old, dict | list | tuple) and not isinstance(value, dict | list | tuple):
            raise OverrideError(f"key {key!r} names a table or list, not a value")
        container[index] = value
    return out


def substitute(value: Any, variables: dict[str, float], key: str) -> Any:
    """Replace `{NAME}` in a string value by the variable's value (full precision)."""
    if not isinstance(value, str):
        return value

    def one(m: re.Match[str]) -> str:
        name = m.group(1)
        if name not in variables:
            have = ", ".join(sorted(variables)) or "none"
            raise OverrideError(f"key {key!r}: no variable var.{name} (have: {have})")
        return repr(float(variables[name]))

    return _TEMPLATE.sub(one, value)
