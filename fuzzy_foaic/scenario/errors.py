"""Scenario errors: :class:`ScenarioError`, one line, and the echo of a refused key or value."""

from __future__ import annotations

from typing import Any

from .bounds import KEY_MAX, MESSAGE_MAX


class ScenarioError(ValueError):
    """A malformed or inconsistent scenario: one line naming the key and the allowed values.

    The message is kept to one line of at most :data:`MESSAGE_MAX` characters
    (line breaks escaped, an over-long message cut), whatever the input echoed in it.
    """

    def __init__(self, message: object = "") -> None:
        text = str(message).replace("\r", "\\r").replace("\n", "\\n")
        if len(text) > MESSAGE_MAX:
            text = text[: MESSAGE_MAX - 5] + " ..."
        super().__init__(text)


def _show(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters (error messages echo what they refuse)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 5] + "...'" if isinstance(value, str) else text[:limit] + "..."


def _show_key(key: Any) -> str:
    """A key as it reads in a dotted path (quoted when it is not a bare TOML key)."""
    if isinstance(key, str) and key and len(key) <= KEY_MAX and all(c.isalnum() or c in "-_" for c in key):
        return key
    return _show(key, 40)
