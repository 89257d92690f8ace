"""One preset mechanism for every method's config, and ``--set key=value`` overrides.

Every method module (``ilcl``, ``baselines.*``) holds a config dataclass and ``PRESETS``, a dict
``budget -> overrides`` (the budgets it has of ``quick`` | ``class`` | ``paper``; another budget is
refused naming them); its ``learn(..., budget=, config=)`` builds the config with
:func:`make_config`: the dataclass defaults, then ``PRESETS[budget]``, then the caller's
``config`` (None, a dict of overrides, or an instance used as is).  Overrides are nested
dicts: a field holding a config dataclass (ILCL's ``crl``, ``mining``; the baselines' ``ppo``)
takes a dict of *its* fields, merged into the preset's, at any depth.

:func:`parse_sets` turns the CLI's ``--set crl.total_steps=2000 --set mining.patience=5`` into
exactly that dict, each value parsed as a JSON-ish literal and checked against the field's type;
:func:`flat_sets` turns it back into the ``key=value`` strings (what a run folder records).
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from typing import Any, Iterable, Mapping

__all__ = ["make_config", "merge", "parse_sets", "flat_sets", "SetError"]


class SetError(ValueError):
    """A ``--set`` override that does not fit the config: ``key`` names it."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}")
        self.key = key


def merge(base: Mapping, over: Mapping) -> dict:
    """``base`` updated with ``over``, nested dicts merged key by key (neither is changed)."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            value = merge(out[key], value)
        out[key] = dict(value) if isinstance(value, Mapping) else value
    return out


def _nested(cls) -> dict[str, Any]:
    """``{field: default instance}`` of the fields of ``cls`` that hold a config dataclass."""
    default = cls()
    return {f.name: getattr(default, f.name) for f in dataclasses.fields(cls)
            if dataclasses.is_dataclass(getattr(default, f.name))}


def _build(default, overrides: Mapping, where: str):
    """``default`` (a dataclass instance) with ``overrides`` applied, nested dicts recursively."""
    cls = type(default)
    names = {f.name for f in dataclasses.fields(cls)}
    nested = {n: getattr(default, n) for n in names
              if dataclasses.is_dataclass(getattr(default, n))}
    unknown = sorted(set(overrides) - names)
    for key in unknown:
        for name, sub in nested.items():
            if key in {f.name for f in dataclasses.fields(sub)}:
                raise ValueError(f"{where}.{key} is a setting of its {name!r} config now: pass "
                                 f"{{{name!r}: {{{key!r}: ...}}}}")
    if unknown:
        inside = f"unknown {cls.__name__} fields in {where}" if "." in where else \
            f"unknown {where} fields"
        raise ValueError(f"{inside}: {', '.join(unknown)}")
    kw = {}
    for key, value in overrides.items():
        if key in nested and isinstance(value, Mapping):
            value = _build(nested[key], value, f"{where}.{key}")
        kw[key] = value
    return dataclasses.replace(default, **kw)


def make_config(cls, config, budget: str, presets: Mapping[str, Mapping]):
    """An instance of the dataclass ``cls``: its defaults, ``presets[budget]``, then ``config``.

    ``config`` is None, a dict of overrides (nested dicts for nested configs) or an instance of
    ``cls`` (used as is).  A key of a nested config given at the top level (the flat layout of
    older versions) is refused with the nested spelling; unknown keys raise a ValueError.
    """
    from .harness import BUDGETS, check_budget

    check_budget(budget)
    if budget not in presets:
        have = ", ".join(b for b in BUDGETS if b in presets)
        raise ValueError(f"budget {budget!r} is not a budget of {cls.__name__} (it has: {have})")
    if isinstance(config, cls):
        return config
    if config is not None and not isinstance(config, Mapping):
        raise TypeError(f"config must be None, a dict or a {cls.__name__}, "
                        f"got {type(config).__name__}")
    return _build(cls(), merge(presets.get(budget, {}), config or {}), cls.__name__)


def _literal(text: str):
    """A JSON-ish literal: JSON (numbers, true/false/null, lists, quoted strings), Python's
    True / False / None, else the text itself."""
    py = {"True": True, "False": False, "None": None}
    if text in py:
        return py[text]
    try:
        return json.loads(text)
    except ValueError:
        return text


def _check(value, hint, text: str):
    """``value`` as the type ``hint`` wants it (int -> float, list -> tuple), or a ValueError."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        errors = []
        options = typing.get_args(hint)
        for option in sorted(options, key=lambda o: o is str):    # str last: it takes any text
            try:
                return _check(value, option, text)
            except ValueError as e:
                errors.append(str(e))
        raise ValueError(" or ".join(dict.fromkeys(errors)))
    if hint is type(None):
        if value is None:
            return None
        raise ValueError("expected None")
    if hint is bool:
        if isinstance(value, bool):
            return value
        raise ValueError("expected true or false")
    if hint is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise ValueError("expected an integer")
    if hint is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        raise ValueError("expected a number")
    if hint is str:
        if isinstance(value, str):
            return value
        if text.strip() and not text.strip().startswith(("[", "{", '"')):
            return text                    # "--set lagrangian=pid" or a name that parses as 1
        raise ValueError("expected a string")
    if origin is tuple:
        args = typing.get_args(hint)
        if isinstance(value, list):
            item = args[0] if len(args) == 2 and args[1] is Ellipsis else None
            if item is not None:
                return tuple(_check(v, item, json.dumps(v)) for v in value)
            if len(value) == len(args):
                return tuple(_check(v, a, json.dumps(v)) for v, a in zip(value, args))
        raise ValueError("expected a list such as [64,64]")
    raise ValueError(f"a field of type {hint} cannot be set from the command line")


def parse_sets(cls, items: Iterable[str]) -> dict:
    """The nested overrides dict of ``--set key=value`` items for the config dataclass ``cls``.

    ``key`` is dotted into nested configs (``crl.total_steps``); ``value`` a JSON-ish literal
    (int, float, true/false, null/None, a string, a list for tuple fields) checked against the
    field's annotation.  A :class:`SetError` naming the key if it is unknown, names a nested
    config instead of one of its fields, is given twice or its value has the wrong type.
    """
    out: dict = {}
    seen: set[str] = set()
    for item in items:
        key, eq, text = str(item).partition("=")
        key = key.strip()
        if not eq or not key:
            raise SetError(item, "expected key=value, e.g. crl.total_steps=2000")
        if key in seen:
            raise SetError(key, "given twice")
        seen.add(key)
        target, where, path = cls, cls.__name__, key.split(".")
        node = out
        for i, name in enumerate(path):
            fields = {f.name: f for f in dataclasses.fields(target)}
            if name not in fields:
                raise SetError(key, f"{where} has no field {name!r} (fields: "
                                    f"{', '.join(fields)})")
            hint = typing.get_type_hints(target)[name]
            nested = _nested(target).get(name)
            last = i == len(path) - 1
            if nested is not None:
                if last:
                    sub = ", ".join(f.name for f in dataclasses.fields(nested)[:3])
                    raise SetError(key, f"is a group of settings; set its fields, e.g. "
                                        f"{key}.{sub.split(', ')[0]} (fields: {sub}, ...)")
                if not isinstance(node.get(name, {}), dict):
                    raise SetError(key, f"{'.'.join(path[:i + 1])} is set as a value too")
                node = node.setdefault(name, {})
                target, where = type(nested), f"{where}.{name}"
                continue
            if not last:
                raise SetError(key, f"{where}.{name} is a value, not a group of settings")
            try:
                node[name] = _check(_literal(text.strip()), hint, text.strip())
            except ValueError as e:
                raise SetError(key, f"bad value {text!r}: {e}") from None
    return out


def flat_sets(overrides: Mapping, prefix: str = "") -> list[str]:
    """``key=value`` strings of a nested overrides dict (the inverse of :func:`parse_sets`)."""
    out = []
    for key, value in overrides.items():
        if isinstance(value, Mapping):
            out += flat_sets(value, f"{prefix}{key}.")
        else:
            v = list(value) if isinstance(value, tuple) else value
            out.append(f"{prefix}{key}={v if isinstance(v, str) else json.dumps(v)}")
    return out
