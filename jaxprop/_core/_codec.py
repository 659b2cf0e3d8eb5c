"""One codec for typed results: dataclasses (and equinox Modules) to JSON-ready values and back, driven by the
fields' annotations.

`encode(value)` writes a dataclass field by field (a field's `metadata` may say `json_key` for another name,
`json_omit_none` to leave it out when None, `json=False` to skip it), enums as their values, arrays and tuples as
lists, non-finite floats as None (strict JSON has no NaN: this is the one NaN policy of every file jaxprop writes,
and `decode` reads null back as NaN). A class may add computed entries after its fields with a method
`json_extra(self) -> dict` (a summary, a derived flag; encoded the same way, and skipped by `decode`, which takes
their names from the class attribute `json_computed`). An object with its own `to_json` (a model kind, say) writes
itself.

`decode(cls, doc, where)` reads a document back into `cls` by the annotations of its fields: `float`, `int`,
`bool`, `str`, `Literal[...]`, enums, `X | None`, `tuple[X, ...]`, `tuple[X, Y]`, `list[X]`, `dict[str, X]`,
nested dataclasses and `Any`. A `float` field reads null as NaN (what `encode` wrote). It is strict otherwise: an
unknown or missing key, a boolean where a number belongs, a string where a number belongs, an infinite number raise
a `ValueError` that names the field's path (`where.field[2].name`).

`JsonCodec` is the mixin that gives a dataclass `to_json()` and `from_json(doc)` by this codec.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import numbers
import types
import typing
from collections.abc import Mapping
from pathlib import PurePath
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

import numpy as np

__all__ = ["JsonCodec", "decode", "encode"]

T = TypeVar("T")


def encode(value: Any) -> Any:
    """`value` as plain JSON types (dict, list, str, int, float, bool, None); see the module docstring."""
    own = getattr(type(value), "to_json", None)
    if own is not None and own is not JsonCodec.to_json and not isinstance(value, type):
        return value.to_json()
    if isinstance(value, enum.Enum):
        return encode(value.value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return _encode_fields(value)
    if isinstance(value, Mapping):
        return {str(k): encode(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [encode(v) for v in value]
    if isinstance(value, PurePath):
        return str(value)
    if value is None or isinstance(value, str | bool):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        x = float(value)
        return x if math.isfinite(x) else None
    if hasattr(value, "__array__"):
        array = np.asarray(value)
        if array.dtype == bool:
            return array.tolist()
        if array.ndim == 0:
            return encode(array.item())
        return encode(array.tolist())
    raise TypeError(f"cannot encode a {type(value).__name__} as JSON")


def _encode_fields(value: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for field in dataclasses.fields(value):
        if not field.metadata.get("json", True):
            continue
        item = getattr(value, field.name)
        if item is None and field.metadata.get("json_omit_none", False):
            continue
        out[field.metadata.get("json_key", field.name)] = encode(item)
    extra = getattr(value, "json_extra", None)
    if extra is not None:
        out.update({str(k): encode(v) for k, v in extra().items()})
    return out


def decode(cls: type[T], doc: Any, where: str) -> T:
    """`doc` read back into the dataclass `cls` (see the module docstring); errors name `where` and the field.
    Unknown keys are refused, unless the class says `json_unknown = "ignore"` (documents written by later versions
    with more fields)."""
    if not isinstance(doc, dict):
        raise ValueError(f"{where}: expected a JSON object, got {type(doc).__name__}")
    hints = get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if f.metadata.get("json", True)]  # type: ignore[arg-type]
    keys = {f.metadata.get("json_key", f.name): f for f in fields}
    computed = set(getattr(cls, "json_computed", ()))
    unknown = sorted(str(k) for k in doc if k not in keys and k not in computed)
    if unknown and getattr(cls, "json_unknown", "refuse") != "ignore":
        raise ValueError(f"{where}: unknown field(s) {', '.join(unknown)}")
    values: dict[str, Any] = {}
    for key, field in keys.items():
        if key not in doc:
            has_default = field.default is not dataclasses.MISSING or field.default_factory is not dataclasses.MISSING
            if has_default or field.metadata.get("json_omit_none", False):
                continue
            raise ValueError(f"{where}: missing field {key!r}")
        values[field.name] = _decode(hints[field.name], doc[key], f"{where}.{key}")
    return cls(**values)


def _decode(hint: Any, value: Any, where: str) -> Any:
    origin, args = get_origin(hint), get_args(hint)
    if hint is Any:
        return value
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        options = [a for a in args if a is not type(None)]
        errors = []
        for option in options:
            try:
                return _decode(option, value, where)
            except ValueError as error:
                errors.append(str(error))
        raise ValueError(errors[0] if len(errors) == 1 else f"{where}: {value!r} fits none of its types")
    if origin is Literal:
        if value not in args:
            raise ValueError(f"{where}: must be one of {', '.join(repr(a) for a in args)}, got {value!r}")
        return value
    if origin in (tuple, list):
        if not isinstance(value, list):
            raise ValueError(f"{where}: expected a list, got {type(value).__name__}")
        if origin is tuple and not (len(args) == 2 and args[1] is Ellipsis):
            if len(value) != len(args):
                raise ValueError(f"{where}: expected {len(args)} items, got {len(value)}")
            return tuple(_decode(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
        item = args[0] if args else Any
        items = [_decode(item, v, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin in (dict, Mapping, typing.Mapping):
        if not isinstance(value, dict):
            raise ValueError(f"{where}: expected an object, got {type(value).__name__}")
        item = args[1] if len(args) == 2 else Any
        return {str(k): _decode(item, v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        try:
            return hint(value)
        except ValueError:
            known = ", ".join(repr(m.value) for m in hint)
            raise ValueError(f"{where}: must be one of {known}, got {value!r}") from None
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        own = getattr(hint, "from_json", None)
        if own is not None and getattr(own, "__func__", None) is not JsonCodec.from_json.__func__:
            return own(value)
        return decode(hint, value, where)
    if hint is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{where}: must be true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{where}: must be an integer, got {value!r}")
        return value
    if hint is float:
        if value is None:
            return float("nan")  # `encode` writes a non-finite number as null
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise ValueError(f"{where}: must be a finite number, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ValueError(f"{where}: must be a string, got {value!r}")
        return value
    raise TypeError(f"{where}: the codec cannot read a field of type {hint!r}")


class JsonCodec:
    """Mixin for a frozen dataclass: `to_json()` and `from_json(doc)` by this module's codec."""

    def to_json(self) -> dict[str, Any]:
        """The fields as a JSON-ready dict (non-finite numbers as null)."""
        return _encode_fields(self)

    @classmethod
    def from_json(cls, doc: Any, where: str | None = None) -> Any:
        """Inverse of `to_json`: strict, errors name `where` (default: the class name) and the field."""
        return decode(cls, doc, where or cls.__name__)
