"""Scenario errors: :class:`ScenarioError`, one line, and the echo of a refused key or value."""

from __future__ import annotations

import os
from pathlib import Path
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


def show_value(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters (error messages echo what they refuse)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 5] + "...'" if isinstance(value, str) else text[:limit] + "..."


def show_key(key: Any) -> str:
    """A key as it reads in a dotted path (quoted when it is not a bare TOML key)."""
    if isinstance(key, str) and key and len(key) <= KEY_MAX and all(c.isalnum() or c in "-_" for c in key):
        return key
    return show_value(key, 40)


def check_input_path(name: str | os.PathLike) -> Path:
    """``name`` as a path, or a :class:`ScenarioError` of one line where the system cannot even
    look it up (a name over the file system's limit, a path too long, a NUL byte, a loop of
    links, no permission); a path that does not exist is left to the caller."""
    path = Path(name)
    try:
        os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        pass
    except (OSError, ValueError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        longest = max((len(os.fsencode(part)) for part in path.parts), default=0)
        extra = f"; its longest name is {longest} bytes" if longest > 255 else ""
        raise ScenarioError(f"{show_value(str(name))}: not a usable path ({reason}{extra})") from None
    return path
