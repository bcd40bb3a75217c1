"""Settings files: a YAML file read into nested frozen dataclasses, every bad key or value named with its
file and line in one line.

A command's settings are a dataclass whose fields are sections (dataclasses themselves) or values;
:func:`read_settings` checks each key against the field names (a close match is suggested), each
value against the field's type (bool, int, float, str, None, tuples, mappings, nested dataclasses)
and then lets the dataclass check its ranges in ``__post_init__``: a ``ValueError`` there is reported
at the line of the key it names. :func:`dump_settings` writes the YAML that reads back to the same
object. Plain data only (``yaml.safe_load``); no torch.
"""

from __future__ import annotations

import dataclasses
import difflib
import os
import re
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")
KeyPath = tuple[str, ...]


class SettingsError(ValueError):
    """A settings file or value that cannot be used; the message is one line naming the file and line."""


def _suggest(key: str, known: list[str]) -> str:
    close = difflib.get_close_matches(str(key), known, n=2, cutoff=0.6)
    return f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""


def _key_lines(node: yaml.Node | None, path: KeyPath = ()) -> dict[KeyPath, int]:
    """Key path -> 1-based line of the key (of the value for the top level) in the composed YAML."""
    lines: dict[KeyPath, int] = {}
    if isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            if isinstance(key, yaml.ScalarNode):
                sub = (*path, str(key.value))
                lines[sub] = key.start_mark.line + 1
                lines.update(_key_lines(value, sub))
    return lines


class _Reader:
    """Converts plain YAML data to a dataclass, raising :class:`SettingsError` at the right line."""

    def __init__(self, where: str, lines: Mapping[KeyPath, int]):
        self.where, self.lines = where, lines

    def fail(self, path: KeyPath, message: str) -> SettingsError:
        for n in range(len(path), 0, -1):  # the key itself, else its nearest section that has a line
            if path[:n] in self.lines:
                return SettingsError(f"{self.where}:{self.lines[path[:n]]}: {'.'.join(path)}: {message}")
        return SettingsError(f"{self.where}: {'.'.join(path) or 'top level'}: {message}")

    def dataclass(self, cls: type[T], data: Any, path: KeyPath) -> T:
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            raise self.fail(path, f"expected a mapping of {cls.__name__} keys, got {_shown(data)}")
        hints = typing.get_type_hints(cls)
        fields = [f.name for f in dataclasses.fields(cls) if f.init]  # type: ignore[arg-type]
        kwargs = {}
        for key, value in data.items():
            if key not in fields:
                raise self.fail((*path, str(key)), f"unknown key{_suggest(str(key), fields)}")
            kwargs[key] = self.value(hints[key], value, (*path, key))
        try:
            return cls(**kwargs)
        except (ValueError, TypeError) as e:
            named = [k for k in kwargs if re.search(rf"\b{re.escape(k)}\b", str(e))]
            raise self.fail((*path, named[0]) if named else path, str(e).splitlines()[0]) from None

    def value(self, hint: Any, value: Any, path: KeyPath) -> Any:
        origin, args = typing.get_origin(hint), typing.get_args(hint)
        if hint is Any:
            return value
        if origin in (typing.Union, types.UnionType):
            if value is None and type(None) in args:
                return None
            options = [a for a in args if a is not type(None)]
            if len(options) == 1:
                return self.value(options[0], value, path)
            return value
        if dataclasses.is_dataclass(hint):
            return self.dataclass(hint, value, path)  # type: ignore[arg-type]
        if origin is tuple:
            if not isinstance(value, list | tuple):
                raise self.fail(path, f"expected a list, got {_shown(value)}")
            if len(args) == 2 and args[1] is Ellipsis:
                return tuple(self.value(args[0], v, path) for v in value)
            if len(args) != len(value):
                raise self.fail(path, f"expected a list of {len(args)} values, got {len(value)}")
            return tuple(self.value(a, v, path) for a, v in zip(args, value))
        if origin in (Mapping, dict, typing.Mapping, typing.Dict):  # noqa: UP006
            if not isinstance(value, Mapping):
                raise self.fail(path, f"expected a mapping, got {_shown(value)}")
            return {str(k): self.value(args[1] if args else Any, v, (*path, str(k))) for k, v in value.items()}
        return self.scalar(hint, value, path)

    def scalar(self, hint: Any, value: Any, path: KeyPath) -> Any:
        if hint is bool:
            if not isinstance(value, bool):
                raise self.fail(path, f"expected true or false, got {_shown(value)}")
            return value
        if hint is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise self.fail(path, f"expected an integer, got {_shown(value)}")
            return value
        if hint is float:
            if isinstance(value, str):  # YAML 1.1 reads 1e-3 (no dot) as a string
                try:
                    value = float(value)
                except ValueError:
                    pass
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise self.fail(path, f"expected a number, got {_shown(value)}")
            return float(value)
        if hint is str:
            if not isinstance(value, str):
                raise self.fail(path, f"expected a string, got {_shown(value)}")
            return value
        return value


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def settings_from_mapping(cls: type[T], data: Mapping[str, Any] | None, where: str = "settings") -> T:
    """``cls`` built from plain data (a parsed YAML document), checked as :func:`read_settings` does."""
    return _Reader(where, {}).dataclass(cls, data, ())


def read_settings(cls: type[T], path: str | os.PathLike) -> T:
    """Read the YAML file ``path`` into the dataclass ``cls``; keys left out keep their defaults.

    Raises :class:`SettingsError` (one line, ``FILE:LINE: section.key: problem``) for a missing or
    unreadable file, invalid YAML, an unknown key (with a close match suggested), a value of the wrong
    type or one that the dataclass refuses.
    """
    where = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SettingsError(f"{where}: no such settings file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise SettingsError(f"{where}: cannot read the settings file ({type(e).__name__})") from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = f":{mark.line + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise SettingsError(f"{where}{line}: not valid YAML: {problem}") from None
    if data is not None and not isinstance(data, Mapping):
        raise SettingsError(f"{where}:1: expected a mapping of sections at the top level, got {_shown(data)}")
    return _Reader(where, _key_lines(node)).dataclass(cls, data, ())


def to_plain(obj: Any) -> Any:
    """A settings object as plain YAML data: dataclasses and mappings as dicts, tuples as lists."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.init}
    if isinstance(obj, Mapping):
        return {str(k): to_plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_plain(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item):  # numpy scalars
        return obj.item()
    return obj


def dump_settings(obj: Any) -> str:
    """``obj`` as YAML in field order; :func:`read_settings` reads it back to an equal object."""
    return yaml.safe_dump(to_plain(obj), sort_keys=False, default_flow_style=False)


def replace_section(settings, section: str, **values):
    """``settings`` (a frozen dataclass of sections) with the given keys of one section replaced: how a command
    line's flags override a settings file (None values, the flags not given, are left as they are)."""
    given = {k: v for k, v in values.items() if v is not None}
    if not given:
        return settings
    try:
        part = dataclasses.replace(getattr(settings, section), **given)
    except ValueError as e:
        raise SettingsError(f"command line: {str(e).splitlines()[0]}") from None
    return dataclasses.replace(settings, **{section: part})
