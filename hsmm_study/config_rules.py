"""Value rules of the structured-config schemas, written next to the fields they constrain.

A schema field carries its rules as dataclass field metadata, e.g.
``reg: float = rule(1e-2, above=0)``; :func:`validate_config` (the one value check)
checks every field of every schema-typed node of a config against them. Closed sets of words are
not rules but ``enum.StrEnum`` field types, which OmegaConf checks at composition.

This module imports nothing of the package (only OmegaConf), so every schema module
(``sim``, ``study``, ``data``) can use it without importing Hydra or each other.
"""

from __future__ import annotations

import dataclasses
import difflib
import enum
import math
import typing
from collections.abc import Callable
from dataclasses import MISSING, dataclass, field
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import (
    ConfigAttributeError,
    ConfigKeyError,
    KeyValidationError,
    OmegaConfBaseException,
    ValidationError,
)

#: The metadata key of a field's :class:`Rule`.
RULE_KEY = "rule"


@dataclass(frozen=True)
class Range:
    """``low <= value <= high`` (``<`` where open); a bound of None is unbounded."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    unit: str = ""
    #: Appended to the description, e.g. " (above the floor)".
    note: str = ""
    #: Values outside the bounds that are allowed anyway (e.g. -1: all cores).
    also: tuple = ()
    #: Values inside the bounds that are not allowed (e.g. 0 processes).
    exclude: tuple = ()
    #: Replaces the generated description (e.g. "a positive number of processes or -1").
    text: str | None = None

    def contains(self, value) -> bool:
        if value in self.exclude:
            return False
        if value in self.also:
            return True
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return False
        return not (self.high is not None
                    and (value >= self.high if self.high_open else value > self.high))

    def describe(self) -> str:
        if self.text is not None:
            return self.text
        unit = f" {self.unit}" if self.unit else ""
        if self.low is not None and self.high is not None:
            text = (f"in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}"
                    f"{')' if self.high_open else ']'}")
        elif self.low is not None:
            text = f"{'>' if self.low_open else '>='} {self.low:g}"
        elif self.high is not None:
            text = f"{'<' if self.high_open else '<='} {self.high:g}"
        else:
            text = "a number"
        return f"{text}{unit}{self.note}"


#: ``check(value, node, prefix)`` -> None when fine, else the message after "config key K ".
Check = Callable[[Any, dict, str], "str | None"]


@dataclass(frozen=True)
class Rule:
    """What a field's value must satisfy. ``range`` applies to a number, to each item of a
    list and to each value of a mapping (lists in a mapping: each of their items);
    ``min_items``/``unique`` to a list (``what`` names its items in messages); ``check``
    sees the whole node for rules between fields. None (unset) values are not checked."""

    range: Range | None = None
    min_items: int | None = None
    unique: bool = False
    what: str = "value"
    check: Check | None = None
    #: For an untyped mapping field (e.g. ``dataset: Any``): ``schema(values)`` -> the
    #: dataclass whose rules apply to it (None: unchecked).
    schema: Callable[[dict], type | None] | None = None


def rule(default: Any = MISSING, *, default_factory: Any = MISSING, range: Range | None = None,
         at_least: float | None = None, above: float | None = None, unit: str = "",
         note: str = "", min_items: int | None = None, unique: bool = False,
         what: str = "value", check: Check | None = None,
         schema: Callable[[dict], type | None] | None = None) -> Any:
    """A dataclass ``field`` with its :class:`Rule` as metadata; ``at_least``/``above``
    are short for ``Range(low=...)`` (closed/open)."""
    if at_least is not None:
        range = Range(low=at_least, unit=unit, note=note)
    elif above is not None:
        range = Range(low=above, low_open=True, unit=unit, note=note)
    metadata = {RULE_KEY: Rule(range=range, min_items=min_items, unique=unique, what=what,
                               check=check, schema=schema)}
    if default_factory is not MISSING:
        return field(default_factory=default_factory, metadata=metadata)
    return field(default=default, metadata=metadata)


def fraction(default: Any = MISSING, **kwargs) -> Any:
    """A field in (0, 1] (a fraction of the data)."""
    return rule(default, range=Range(0, 1, low_open=True), **kwargs)


def probability(default: Any = MISSING, **kwargs) -> Any:
    """A field in (0, 1) (a significance level)."""
    return rule(default, range=Range(0, 1, low_open=True, high_open=True), **kwargs)


def _article(word: str) -> str:
    return f"an {word}" if word[:1] in "aeiou" else f"a {word}"


def check_value(where: str, value, spec: Rule, node: dict, prefix: str) -> None:
    """``ValueError`` naming ``where``, the rule and the value when ``value`` breaks ``spec``."""
    if value is None or value == "???":  # unset: the schema's own check names a MISSING one
        return
    if isinstance(value, list):
        if spec.min_items is not None and len(value) < spec.min_items:
            raise ValueError(f"config key {where} must list at least "
                             f"{'one' if spec.min_items == 1 else spec.min_items} {spec.what}, "
                             f"found {value!r}")
        if spec.unique and len(set(value)) != len(value):
            raise ValueError(f"config key {where} lists {_article(spec.what)} twice: {value!r}")
    if spec.range is not None:
        _check_range(where, value, spec.range)
    if spec.check is not None:
        problem = spec.check(value, node, prefix)
        if problem:  # "[i] ...", ": ..." follow the key directly
            raise ValueError(f"config key {where}{'' if problem[0] in '[.:' else ' '}{problem}")


def _check_range(where: str, value, bounds: Range) -> None:
    if isinstance(value, dict):
        for key, item in value.items():
            _check_range(f"{where}.{key}", item, bounds)
        return
    if isinstance(value, list):
        for i, item in enumerate(value):
            _check_range(f"{where}[{i}]", item, bounds)
        return
    if value is None or value == "???":
        return
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"config key {where} must be a number {bounds.describe()}, "
                         f"found {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"config key {where} must be finite, found {value!r}")
    if not bounds.contains(value):
        raise ValueError(f"config key {where} must be {bounds.describe()}, found {value!r}")


def _rules(schema: type) -> list[tuple[str, Any]]:
    """(field name, :class:`~hsmm_study.config_rules.Rule`) of the fields of ``schema``
    that carry one."""
    return [(f.name, f.metadata[RULE_KEY]) for f in dataclasses.fields(schema)
            if RULE_KEY in f.metadata]


def validate_config(cfg, prefix: str = "") -> None:
    """The one value check of a config: every field of every schema-typed node of ``cfg``
    (a DictConfig or a structured-config dataclass) against the rule in its field metadata
    (:mod:`hsmm_study.config_rules`).

    ``ValueError`` "config key K must be R, found V" for the first bad value (``K`` the full
    key, ``prefix`` prepended, e.g. ``"sim"`` for a lone ``sim`` node); a value of the
    wrong type or not among an Enum field's members is a ``ValueError`` too (OmegaConf's
    check, rephrased by :func:`describe_validation_error`). None values are not checked.
    """
    prefix = f"{prefix}." if prefix and not prefix.endswith(".") else prefix
    if dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        try:
            cfg = OmegaConf.structured(cfg)
        except OmegaConfBaseException as error:
            raise ValueError(describe_validation_error(error, prefix)) from error
    if not isinstance(cfg, DictConfig):
        raise TypeError(f"validate_config needs a DictConfig or a config dataclass, found "
                        f"{type(cfg).__name__}")
    plain = OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)

    def walk(node: DictConfig, values: dict, where: str, schema: Any = None) -> None:
        schema = schema or node._metadata.object_type
        children: dict[str, Any] = {}
        if dataclasses.is_dataclass(schema):
            for name, spec in _rules(schema):
                if name in values:
                    check_value(f"{where}{name}", values[name], spec, values, where)
                    if spec.schema is not None and isinstance(values[name], dict):
                        children[name] = spec.schema(values[name])
        for key in node.keys():
            child = node._get_node(key)
            if isinstance(child, DictConfig) and isinstance(values.get(key), dict):
                walk(child, values[key], f"{where}{key}.", children.get(str(key)))

    walk(cfg, plain, prefix)


#: What a value of each plain field type must be, in messages.
_TYPE_WORDS = {int: "an integer", float: "a number", bool: "true or false", str: "a string",
               list: "a list", dict: "a mapping"}


def _field_type(error: OmegaConfBaseException) -> Any:
    """The declared type of the value ``error`` is about: the schema field's annotation, or
    the item/value type of a typed list or mapping (None when the error does not say)."""
    schema, key, ref = error.object_type, error.key, error.ref_type
    if dataclasses.is_dataclass(schema) and isinstance(key, str):
        try:
            return typing.get_type_hints(schema).get(key)
        except (NameError, TypeError):  # an annotation that does not resolve here
            return None
    ref = _without_none(ref)
    if typing.get_origin(ref) in (list, dict):
        return typing.get_args(ref)[-1]
    return None


def _without_none(annotation: Any) -> Any:
    """``X`` of ``X | None`` (``Optional[X]``), else ``annotation``."""
    args = typing.get_args(annotation)
    if type(None) in args and len(args) == 2:
        return next(a for a in args if a is not type(None))
    return annotation


def _allowed(annotation: Any) -> str | None:
    """``one of [...]`` for an Enum, ``an integer`` ... for a plain type (None: unknown)."""
    optional = type(None) in typing.get_args(annotation)
    annotation = _without_none(annotation)
    if isinstance(annotation, type) and issubclass(annotation, enum.Enum):
        text = f"one of {[member.name for member in annotation]}"
    else:
        text = _TYPE_WORDS.get(typing.get_origin(annotation) or annotation)
    return f"{text} or null" if text and optional else text


def _valid_keys(error: OmegaConfBaseException) -> list[str]:
    """The keys of the node an unknown key was looked up in: its schema's fields, else the
    keys the composed node has."""
    if dataclasses.is_dataclass(error.object_type):
        return sorted(f.name for f in dataclasses.fields(error.object_type))
    if isinstance(error.parent_node, DictConfig):
        return sorted(str(k) for k in error.parent_node.keys())
    return []


def _unknown_key(key: str, valid: list[str]) -> str:
    parent, _, name = key.rpartition(".")
    if not valid:  # an open mapping such as study.scales, empty here
        return (f"config key {key} is not in the config: {parent or 'the config'} is an empty "
                f"mapping; add an entry with '+{key}=...' or set the whole mapping with "
                f"'++{parent}={{...}}'")
    close = difflib.get_close_matches(name, valid, n=1)
    guess = f" (did you mean {parent + '.' if parent else ''}{close[0]}?)" if close else ""
    level = f"under {parent}" if parent else "at the top level"
    return f"config key {key} is not in the config{guess}; valid keys {level}: {', '.join(valid)}"


def describe_validation_error(error: OmegaConfBaseException, prefix: str = "") -> str:
    """One line for an OmegaConf error, from the facts it carries (``full_key``, ``key``,
    ``value``, ``object_type``, ``ref_type``, ``parent_node``): an unknown key names the
    valid keys at its level (and the nearest one); a word outside an Enum field's members or
    a value of the wrong type names the key, what is allowed and the value."""
    key = f"{prefix}{error.full_key}" if error.full_key else None
    where = f"config key {key}" if key else "config"
    if key and isinstance(error, KeyValidationError):  # a mapping key outside its Enum
        key_type = typing.get_args(error.ref_type)[:1]  # Dict[K, V] -> (K,)
        allowed = _allowed(key_type[0]) if key_type else None
        if allowed:
            return (f"config key {key.rpartition('.')[0]} keys must be {allowed}, "
                    f"found {error.key!r}")
    elif key and isinstance(error, ConfigKeyError | ConfigAttributeError):
        return _unknown_key(key, _valid_keys(error))
    elif key and isinstance(error, ValidationError):
        allowed = _allowed(_field_type(error))
        if allowed:
            return f"{where} must be {allowed}, found {error.value!r}"
    message = str(error).splitlines()[0] if str(error) else type(error).__name__
    return f"{where}: {message}"
