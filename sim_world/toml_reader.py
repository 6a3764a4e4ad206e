"""Reading TOML files with one-line errors that name the file and the key.

Shared by the scenario and house readers: each passes its own error type, so a caller catches
one kind of error per file kind.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any


def read_toml(file: Path, error: type[ValueError], what: str) -> dict[str, Any]:
    """A TOML file's tables, or ``error`` with one line saying what is wrong with the file."""
    where = str(file)
    try:
        text = file.read_text(encoding="utf-8")
    except FileNotFoundError as e:
        raise error(f"{where}: no such file; give an existing {what} .toml") from e
    except (OSError, UnicodeDecodeError) as e:
        raise error(f"{where}: cannot read it ({e}); give a UTF-8 TOML file") from e
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise error(f"{where}: not valid TOML: {e}") from e


class TomlReader:
    """Typed access to TOML tables that fails with one-line, file-and-key messages.

    Args:
        source: The file's name, first in every message.
        error: The exception type raised (the module's one-line error).
    """

    def __init__(self, source: str, error: type[ValueError] = ValueError) -> None:
        self.source = source
        self.error = error

    def fail(self, key: str, problem: str) -> Any:
        """Raise the one-line error for a key (a key with control characters escaped)."""
        shown = key if key.isprintable() else repr(key)[1:-1]
        raise self.error(f"{self.source}: {shown}: {problem}")

    def keys(self, table: Mapping[str, Any], prefix: str, allowed: tuple[str, ...]) -> None:
        """Refuse a key the table may not have."""
        for k in table:
            if k not in allowed:
                self.fail(prefix + k, f"unknown key; allowed: {', '.join(allowed)}")

    def typed(self, table: Mapping[str, Any], key: str, kind: type, default: Any = ...,
              prefix: str = "") -> Any:
        """A value of one type (``default`` when absent; missing is an error without one)."""
        if key not in table:
            if default is ...:
                self.fail(prefix + key, "is missing")
            return default
        value = table[key]
        ok = isinstance(value, kind) and not (kind is int and isinstance(value, bool))
        if not ok:
            self.fail(prefix + key, f"is {value!r}; it must be a {kind.__name__}")
        return value

    def number(self, table: Mapping[str, Any], key: str, default: float | None = None,
               prefix: str = "") -> float:
        """A finite number, integer or not (``default`` when absent)."""
        if key not in table:
            if default is None:
                self.fail(prefix + key, "is missing")
            return float(default)  # type: ignore[arg-type]
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                value):
            self.fail(prefix + key, f"is {value!r}; it must be a finite number")
        return float(value)

    def choice(self, table: Mapping[str, Any], key: str, allowed: tuple[str, ...], where: str,
               default: str | None = None) -> str:
        """A string from a fixed set of values."""
        value = self.typed(table, key, str, default=default if default is not None else ...,
                           prefix=where + ".")
        if value not in allowed:
            self.fail(f"{where}.{key}", f"unknown value {value!r}; allowed: {', '.join(allowed)}")
        return str(value)

    def table(self, data: Mapping[str, Any], key: str, allowed: tuple[str, ...]
              ) -> Mapping[str, Any]:
        """A sub-table with only the allowed keys (empty when absent)."""
        value = data.get(key, {})
        if not isinstance(value, dict):
            self.fail(key, f"must be a table ([{key}])")
        self.keys(value, key + ".", allowed)
        return value

    def array(self, data: Mapping[str, Any], key: str) -> list[Any]:
        """An array of tables (empty when absent)."""
        value = data.get(key, [])
        if not isinstance(value, list):
            self.fail(key, f"must be an array of tables ([[{key}]])")
        return value

    def numbers(self, value: Any, key: str, count: int) -> list[float]:
        """A list of exactly ``count`` finite numbers."""
        ok = isinstance(value, list) and len(value) == count and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in value
        )
        if not ok:
            self.fail(key, f"is {value!r}; it must be {count} finite number(s)")
        return [float(v) for v in value]
