"""Runtime checks of a dataclass's field values against its annotations.

Task specs and configs are read from YAML and JSON a user wrote: ``env_id: []`` or ``width: "128"``
parse, and without a check they travel until something far away (a rich table, a torch layer) fails
with a traceback. :func:`check_fields` names the field at construction instead.

The annotations understood are the ones the dataclasses use: ``str``, ``int``, ``float`` (an int is
a float too and numpy's scalars are either; a bool is neither, nor is an infinite or NaN number),
``bool``, ``tuple[X, ...]``, ``tuple[X, Y]``, ``dict[K, V]``, ``list[X]``, unions with ``None``,
``Literal`` and other dataclasses. Anything else is not checked.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import types
import typing
from typing import Any

_CHECKED: dict[type, dict[str, Any]] = {}  # class -> its resolved field annotations


def _describe(value: Any) -> str:
    """``value`` as an error message shows it: its repr, cut to 40 characters, and its type."""
    text = repr(value)
    return f"{text if len(text) <= 40 else text[:37] + '...'} ({type(value).__name__})"


def conforms(value: Any, hint: Any) -> bool:
    """Whether ``value`` is of the type ``hint`` names (see the module docstring for the forms)."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if hint is Any:
        return True
    if hint is type(None) or hint is None:
        return value is None
    if origin in (typing.Union, types.UnionType):
        return any(conforms(value, a) for a in args)
    if origin is typing.Literal:
        return value in args
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:  # numpy's integers too (numbers.Integral)
        return isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if hint is str:
        return isinstance(value, str)
    if origin is tuple:
        if not isinstance(value, tuple):
            return False
        if len(args) == 2 and args[1] is Ellipsis:
            return all(conforms(v, args[0]) for v in value)
        return len(value) == len(args) and all(conforms(v, a) for v, a in zip(value, args))
    if origin is list:
        return isinstance(value, list) and all(conforms(v, args[0]) for v in value) if args else isinstance(
            value, list)
    if origin is dict or hint is dict:
        if not isinstance(value, dict):
            return False
        return not args or all(conforms(k, args[0]) and conforms(v, args[1]) for k, v in value.items())
    if isinstance(hint, type):
        return isinstance(value, hint)
    return True  # a form not listed above is not checked


def describe_type(hint: Any) -> str:
    """``hint`` in the words of a YAML or JSON file's author: ``tuple[float, float]`` is "a list of 2
    numbers", ``dict[str, int]`` "a mapping of text to whole numbers"."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    plain = {str: "text", int: "a whole number", float: "a number", bool: "true or false", dict: "a mapping",
             list: "a list", type(None): "null"}
    if hint in plain:
        return plain[hint]
    if origin in (typing.Union, types.UnionType):
        return " or ".join(describe_type(a) for a in args)
    if origin is typing.Literal:
        return "one of " + ", ".join(map(repr, args))
    if origin is tuple or origin is list:
        if not args:
            return "a list"
        if origin is list or args[-1] is Ellipsis:
            return f"a list of {_plural(args[0])}"
        if len(set(args)) == 1:
            return f"a list of {len(args)} {_plural(args[0])}"
        return "a list of " + ", ".join(describe_type(a) for a in args)
    if origin is dict:
        return f"a mapping of {_plural(args[0])} to {_plural(args[1])}" if args else "a mapping"
    return getattr(hint, "__name__", str(hint))


def _plural(hint: Any) -> str:
    words = {str: "strings", int: "whole numbers", float: "numbers", bool: "true/false values"}
    return words.get(hint) or describe_type(hint).removeprefix("a ").removeprefix("an ")


def check_fields(obj: Any) -> None:
    """Raise ``TypeError`` naming the first field of dataclass ``obj`` whose value does not conform."""
    cls = type(obj)
    hints = _CHECKED.get(cls)
    if hints is None:
        hints = _CHECKED[cls] = typing.get_type_hints(cls)
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if not conforms(value, hints[f.name]):
            raise TypeError(f"{f.name} must be {describe_type(hints[f.name])}, got {_describe(value)}")
