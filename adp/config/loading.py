"""Reading, overriding, printing and hashing configurations.

YAML is read with YAML 1.2 core scalars rather than PyYAML's YAML 1.1 defaults, so that
``1e-5`` is a float, ``on``/``no`` stay strings, ``1:30:00`` is not a base-60 integer and dates
stay strings; a key given twice in one mapping is an error.  Overrides are ``a.b.c=value`` with
the value parsed by the same rules and checked like the file's values.  The hash is the sha256
of the canonical JSON of the resolved config; transition files and checkpoints record it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import re
from collections.abc import Hashable, Iterable
from pathlib import Path
from typing import Any

import yaml

from adp.config.fields import (
    build,
    check_tree,
    coerce,
    error,
    field_help,
    hints,
    is_section,
    join,
    to_data,
    unknown_key,
)
from adp.config.schema import Config
from adp.errors import ConfigError

_BOOL = "tag:yaml.org,2002:bool"
_INT = "tag:yaml.org,2002:int"
_FLOAT = "tag:yaml.org,2002:float"
_TIMESTAMP = "tag:yaml.org,2002:timestamp"
_REPLACED = {_BOOL, _INT, _FLOAT, _TIMESTAMP}


def _yaml12_resolvers() -> dict[Any, list[tuple[str, re.Pattern[str]]]]:
    kept = {
        first: [(tag, rx) for tag, rx in entries if tag not in _REPLACED]
        for first, entries in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }
    extra = [
        (_BOOL, r"true|True|TRUE|false|False|FALSE", "tTfF"),
        (_INT, r"[-+]?[0-9][0-9_]*|0x[0-9a-fA-F]+", "-+0123456789"),
        (
            _FLOAT,
            r"[-+]?(?:[0-9][0-9_]*\.[0-9_]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
            r"|[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN)",
            "-+0123456789.",
        ),
    ]
    for tag, rx, firsts in extra:
        for ch in firsts:
            kept.setdefault(ch, []).insert(0, (tag, re.compile(f"^(?:{rx})$")))
    return kept


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 core scalars and duplicate-key detection."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Hashable] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if isinstance(key, Hashable):
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        "while reading a mapping",
                        node.start_mark,
                        f"found the key {key!r} twice",
                        key_node.start_mark,
                    )
                seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:  # type: ignore[override]
        text = str(self.construct_scalar(node)).replace("_", "")
        return int(text, 16) if text.startswith("0x") else int(text, 10)


class _Dumper(yaml.SafeDumper):
    """Quotes exactly the strings that _Loader would read back as something else."""


_Loader.yaml_implicit_resolvers = _yaml12_resolvers()
_Dumper.yaml_implicit_resolvers = _Loader.yaml_implicit_resolvers
_Loader.add_constructor(_INT, _Loader.construct_yaml_int)
# Lists (ranges, layer widths) read best inline; sections stay in block style.
_Dumper.add_representer(
    list, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True)
)


def load_yaml(text: str, source: str) -> Any:
    """Parse YAML text; syntax errors become a ConfigError naming ``source`` and the line."""
    try:
        stream = io.StringIO(text)
        stream.name = source  # type: ignore[misc]  # PyYAML's error marks show the stream's name
        return yaml.load(stream, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader
    except yaml.YAMLError as exc:
        raise ConfigError(f"{source}: invalid YAML: {exc}") from None


def default_config() -> Config:
    """The configuration with every default."""
    return Config()


def validate_config(cfg: Config, source: str = "<config object>") -> Config:
    """Check a Config built in code (e.g. with dataclasses.replace) as if it were read from YAML."""
    checked = build(Config, config_to_data(cfg), "", source)
    check_tree(checked, "", source)
    return checked


def parse_config(text: str, source: str = "<string>", overrides: Iterable[str] = ()) -> Config:
    """Resolve YAML ``text`` (named ``source`` in messages) and ``overrides`` into a Config."""
    overrides = list(overrides)
    cfg = build(Config, load_yaml(text, source), "", source)
    cfg = apply_overrides(cfg, overrides)
    where = source if not overrides else f"{source} with overrides {' '.join(overrides)}"
    check_tree(cfg, "", where)
    return cfg


def load_config(path: str | Path, overrides: Iterable[str] = ()) -> Config:
    """Read and resolve a config file; every problem is a ConfigError naming the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the config file: {exc.strerror}") from None
    return parse_config(text, str(path), overrides)


def apply_overrides(cfg: Config, overrides: Iterable[str]) -> Config:
    """Apply ``section.key=value`` overrides in order (cross-field rules are checked later)."""
    for text in overrides:
        key, sep, raw = text.partition("=")
        source = f"override {text!r}"
        if not sep or not key.strip():
            raise ConfigError(f"{source}: expected section.key=value")
        parts = key.strip().split(".")
        if any(not p for p in parts):
            raise ConfigError(f"{source}: empty part in the key path {key!r}")
        cfg = _set(cfg, parts, load_yaml(raw, source), "", source)
    return cfg


def _set(obj: Any, parts: list[str], value: Any, path: str, source: str) -> Any:
    cls: type = type(obj)
    name, rest = parts[0], parts[1:]
    fields = {f.name: f for f in dataclasses.fields(obj)}
    if name not in fields:
        raise unknown_key(cls, name, path, source)
    tp = hints(cls)[name]
    sub = join(path, name)
    current = getattr(obj, name)
    if rest:
        if not is_section(tp):
            raise error(source, sub, f"is a value, not a section; cannot set '{'.'.join(rest)}'")
        new = _set(current, rest, value, sub, source)
    elif is_section(tp):
        new = build(tp, value, sub, source, base=current)
    else:
        new = coerce(tp, value, fields[name].metadata, sub, source)
    return dataclasses.replace(obj, **{name: new})


def config_to_data(cfg: Config) -> dict[str, Any]:
    """The resolved config as plain data (dicts and lists), in schema order."""
    data = to_data(cfg)
    assert isinstance(data, dict)
    return data


def config_hash(cfg: Config) -> str:
    """sha256 (hex) of the canonical JSON of the resolved config: stable across key order."""
    canonical = json.dumps(config_to_data(cfg), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def yaml_scalar(value: Any) -> str:
    """One value as single-line YAML (a flow list for lists), quoted where _Loader needs it."""
    # Strings with line breaks or tabs go double-quoted with escapes, so they stay on one line.
    multiline = any(isinstance(v, str) and re.search(r"[\n\r\t]", v) for v in _leaves(value))
    text = yaml.dump(
        value,
        Dumper=_Dumper,
        default_flow_style=True,
        default_style='"' if multiline else None,
        width=1 << 30,
    )
    text = text.rstrip("\n")
    return text[: -len("\n...")] if text.endswith("\n...") else text


def _leaves(value: Any) -> list[Any]:
    return [v for item in value for v in _leaves(item)] if isinstance(value, list) else [value]


def dump_config(cfg: Config, comments: bool = False) -> str:
    """The resolved config as YAML that :func:`parse_config` reads back to an equal Config.

    With ``comments`` every section and key is preceded by its one-line description.
    """
    if not comments:
        return yaml.dump(
            config_to_data(cfg),
            Dumper=_Dumper,
            sort_keys=False,
            default_flow_style=False,
            width=1 << 30,
        )
    lines: list[str] = []
    _emit(cfg, 0, lines)
    return "\n".join(lines).lstrip("\n") + "\n"


def _emit(obj: Any, depth: int, lines: list[str]) -> None:
    pad = "  " * depth
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            lines += ["", f"{pad}# {field_help(f)}", f"{pad}{f.name}:"]
            _emit(value, depth + 1, lines)
        else:
            lines += [f"{pad}# {field_help(f)}", f"{pad}{f.name}: {yaml_scalar(to_data(value))}"]
