"""Keys, shapes and types of a scenario: unknown keys, lists or mappings
where numbers belong (and back), Drake directives' keys; and the same for a
Scenario built in Python (:func:`check_types`)."""

import dataclasses
import math
import numbers
import types
import typing

import numpy as np
from pydrake.multibody.parsing import ModelDirective

from blf_drake.scenario.schema import (
    DIRECTIVE_KEYS,
    SCALAR_OR_LIST,
    Scenario,
    ScenarioError,
)


def yaml_fields(schema) -> dict[str, typing.Any]:
    hints = typing.get_type_hints(schema)
    return {
        f.name: hints[f.name]
        for f in dataclasses.fields(schema)
        if f.metadata.get("yaml", True)
    }


def check_shape(schema, raw, path: str) -> None:
    """Unknown keys, and lists or mappings where numbers belong (and back)."""
    fields = yaml_fields(schema)
    for key, value in raw.items():
        where = f"{path}{key}"
        if key not in fields:
            raise ScenarioError(
                f"unknown key '{where}' (known here: {', '.join(fields)})"
            )
        _check_value(fields[key], value, where)


def _check_drake_keys(kind, value, where: str) -> None:
    """Unknown keys in a directive's mapping (Drake's own types check values)."""
    # A directive's field is typing.Optional[AddModel] and the like.
    kind = next((k for k in typing.get_args(kind) if hasattr(k, "__fields__")), kind)
    if not hasattr(kind, "__fields__"):
        return
    if not isinstance(value, dict):
        raise ScenarioError(f"{where} = {value!r}: must be a mapping of keys")
    known = [f.name for f in kind.__fields__]
    for key in value:
        if key not in known:
            raise ScenarioError(
                f"unknown key '{where}.{key}' (known here: {', '.join(known)})"
            )


def _check_union(check, kind, value, where: str, shown: str) -> None:
    """``check`` of ``value`` against each type of the union ``kind`` in turn;
    refused, with every option's reason, where none accepts it."""
    errors = []
    for option in typing.get_args(kind):
        try:
            check(option, value, where)
            return
        except ScenarioError as error:
            errors.append(str(error).removeprefix(f"{where} = {shown}: "))
    raise ScenarioError(f"{where} = {shown}: {' or '.join(errors)}")


def _optional(kind):
    """T for an optional section ``T | None`` (None stands for its absence)."""
    args = typing.get_args(kind)
    if typing.get_origin(kind) is types.UnionType and type(None) in args:
        (inner,) = [a for a in args if a is not type(None)]
        return inner
    return None


def _check_value(kind, value, where: str) -> None:
    origin = typing.get_origin(kind)
    if _optional(kind) is not None:
        if value is not None:
            _check_value(_optional(kind), value, where)
        return
    if origin is types.UnionType:
        _check_union(_check_value, kind, value, where, repr(value))
        return
    if kind is ModelDirective:
        if not isinstance(value, dict) or len(value) != 1:
            raise ScenarioError(
                f"{where} = {value!r}: must be one directive, a mapping with one of "
                f"the keys {', '.join(DIRECTIVE_KEYS)}"
            )
        (key,) = value
        if key not in DIRECTIVE_KEYS:
            raise ScenarioError(
                f"{where}: unknown directive '{key}' (known: "
                f"{', '.join(DIRECTIVE_KEYS)})"
            )
        _check_drake_keys(DIRECTIVE_KEYS[key], value[key], f"{where}.{key}")
    elif dataclasses.is_dataclass(kind):
        if not isinstance(value, dict):
            raise ScenarioError(f"{where} = {value!r}: must be a mapping of keys")
        check_shape(kind, value, where + ".")
    elif origin is dict:
        if not isinstance(value, dict):
            raise ScenarioError(f"{where} = {value!r}: must be a mapping")
        item_kind = typing.get_args(kind)[1]
        for key, item in value.items():
            _check_value(item_kind, item, f"{where}.{key}")
    elif origin is list:
        item_kind = typing.get_args(kind)[0]
        if where.endswith(SCALAR_OR_LIST) and isinstance(value, int | float):
            return
        if not isinstance(value, list):
            raise ScenarioError(f"{where} = {value!r}: must be a list")
        for i, item in enumerate(value):
            _check_value(item_kind, item, f"{where}[{i}]")
    elif kind is float:
        if isinstance(value, bool) or not isinstance(value, int | float | str):
            raise ScenarioError(f"{where} = {value!r}: must be a number")
        if isinstance(value, str):  # YAML 1.1 reads 1e-4 (no dot) as a string
            try:
                float(value)
            except ValueError:
                raise ScenarioError(f"{where} = {value!r}: must be a number") from None
    elif kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{where} = {value!r}: must be an integer")
    elif kind is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{where} = {value!r}: must be true or false")
    elif kind is str and not isinstance(value, str):
        raise ScenarioError(f"{where} = {value!r}: must be a string")


def check_types(scenario: Scenario) -> None:
    """Every field of ``scenario`` has its schema's type, or a ScenarioError.

    For a Scenario built or changed in Python (``parse_scenario`` gives the
    right types): a field set to a string, None or a mapping where a number
    or list belongs is named here, before any check reads it.
    """
    if not isinstance(scenario, Scenario):
        hint = (
            f" (a name or a path: load it first, prepare(load_scenario({scenario!r})))"
            if isinstance(scenario, str)
            else ""
        )
        raise ScenarioError(
            f"scenario = {_shown(scenario)}: must be a blf_drake.scenario.Scenario"
            f"{hint}"
        )
    _check_instance(Scenario, scenario, "")


def _check_instance(schema, obj, path: str) -> None:
    hints = typing.get_type_hints(schema)
    for field in dataclasses.fields(schema):
        _check_typed(hints[field.name], getattr(obj, field.name), path + field.name)


def _shown(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _check_typed(kind, value, where: str) -> None:
    def refuse(what: str):
        raise ScenarioError(f"{where} = {_shown(value)}: must be {what}")

    origin = typing.get_origin(kind)
    if _optional(kind) is not None:
        if value is not None:
            _check_typed(_optional(kind), value, where)
        return
    if origin is types.UnionType:
        _check_union(_check_typed, kind, value, where, _shown(value))
        return
    if kind is ModelDirective:
        if not isinstance(value, ModelDirective):
            refuse("a pydrake ModelDirective")
    elif dataclasses.is_dataclass(kind):
        if not isinstance(value, kind):
            refuse(f"a {kind.__name__}")
        _check_instance(kind, value, where + ".")
    elif origin is dict:
        if not isinstance(value, dict):
            refuse("a dict")
        item_kind = typing.get_args(kind)[1]
        for key, item in value.items():
            if not isinstance(key, str):
                raise ScenarioError(f"{where}: key {_shown(key)} must be a string")
            _check_typed(item_kind, item, f"{where}.{key}")
    elif origin is list:
        if not isinstance(value, list | tuple | np.ndarray) or np.ndim(value) == 0:
            refuse("a list")
        item_kind = typing.get_args(kind)[0]
        for i, item in enumerate(value):
            _check_typed(item_kind, item, f"{where}[{i}]")
    elif kind is float:
        if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
            refuse("a number")
        try:
            math.isfinite(value)
        except OverflowError:  # an int too large for a float
            refuse("a number a float can hold")
    elif kind is int:
        if isinstance(value, bool | np.bool_) or not isinstance(
            value, numbers.Integral
        ):
            refuse("an integer")
    elif kind is bool:
        if not isinstance(value, bool | np.bool_):
            refuse("True or False")
    elif kind is str and not isinstance(value, str):
        refuse("a string")
