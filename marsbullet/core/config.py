"""Strict validation of scenario parameters.

Parameters are pydantic models that forbid unknown keys, so a misspelt option is an error rather
than a silently ignored default. :func:`validate` turns pydantic's report into one
:class:`InputError` naming the first offending field.
"""

from __future__ import annotations

import types
from typing import Any, TypeVar, Union, get_args, get_origin

from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

from marsbullet.core.errors import InputError

M = TypeVar("M", bound=BaseModel)

#: Deepest nesting of brackets a sweep file or a JSON value may have: our inputs need 4; parsers
#: recurse per level, so a deeper text is refused before it is parsed (no RecursionError).
MAX_DEPTH = 32


def check_depth(text: str, field: str, limit: int = MAX_DEPTH) -> None:
    """InputError naming ``field`` if ``text`` (TOML or JSON) nests ``[`` / ``{`` deeper than
    ``limit``; brackets inside quoted strings do not count. One pass, no recursion."""
    depth, quote, escaped = 0, "", False
    for ch in text:
        if quote:
            if escaped:
                escaped = False
            elif ch == "\\" and quote == '"':
                escaped = True
            elif ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
            if depth > limit:
                raise InputError(field, f"nested deeper than {limit} levels")
        elif ch in "]}":
            depth -= 1
        elif ch == "\n":
            quote = ""  # a TOML or JSON string never spans a line (outside triple quotes)


class StrictModel(BaseModel):
    """Base for every parameter set: unknown keys are rejected, values are not coerced loosely,
    and numbers are finite (NaN and infinity are errors: "unlimited" is spelt None)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _bools_are_not_numbers(cls, data: Any) -> Any:
        # The Python API too (``Params(robots=True)``), not only ``validate``: pydantic would
        # take True as 1 robot.
        if isinstance(data, dict):
            _model_bools(cls, data)
        return data


def _numeric_bool(annotation: Any, value: Any, loc: str) -> None:
    """InputError at ``loc`` for a bool where ``annotation`` wants a number: pydantic takes
    ``true`` as 1, so ``robots = [true]`` in a sweep file would silently run one robot."""
    if get_origin(annotation) in (Union, types.UnionType):
        options = [a for a in get_args(annotation) if a is not type(None)]
        if bool not in options and any(a in (int, float) for a in options):
            if isinstance(value, bool):
                raise InputError(loc, f"expected a number, got {str(value).lower()}")
        if len(options) == 1:
            _numeric_bool(options[0], value, loc)
        return
    if annotation in (int, float):
        if isinstance(value, bool):
            raise InputError(loc, f"expected a number, got {str(value).lower()}")
        return
    origin = get_origin(annotation)
    if origin in (list, tuple) and isinstance(value, (list, tuple)):
        args = get_args(annotation)
        if origin is tuple and args and args[-1] is not Ellipsis:
            items = list(args)
        else:
            items = [args[0] if args else Any] * len(value)
        for i, (tp, v) in enumerate(zip(items, value, strict=False)):
            _numeric_bool(tp, v, f"{loc}.{i}")
        return
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        if isinstance(value, dict):
            _model_bools(annotation, value, f"{loc}.")


def _model_bools(model: type[BaseModel], data: dict[str, Any], prefix: str = "") -> None:
    for name, value in data.items():
        info = model.model_fields.get(name) if isinstance(name, str) else None
        if info is not None:
            _numeric_bool(info.annotation, value, prefix + name)


def _describe(annotation: Any) -> list[str]:
    """What a value of ``annotation`` may be, in the words of the docs (true, none, 'data')."""
    import types
    import typing

    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        return [part for arg in typing.get_args(annotation) for part in _describe(arg)]
    if origin is typing.Literal:
        return [
            repr(v) if isinstance(v, str) else str(v).lower() for v in typing.get_args(annotation)
        ]
    if annotation is type(None):
        return ["none"]
    if annotation is bool:
        return ["true", "false"]
    words = {int: "an integer", float: "a number", str: "a string"}
    return [words.get(annotation, getattr(annotation, "__name__", str(annotation)))]


def _union_field(model: type[BaseModel], loc: tuple) -> tuple[str, str] | None:
    """(field, allowed values) when pydantic names a branch of a union field's type (``x.bool``)
    instead of the field; None otherwise."""
    if len(loc) < 2 or not isinstance(loc[0], str) or not isinstance(loc[1], str):
        return None
    info = model.model_fields.get(loc[0])
    if info is None or get_origin(info.annotation) not in (Union, types.UnionType):
        return None
    allowed = list(dict.fromkeys(_describe(info.annotation)))
    return loc[0], "one of " + ", ".join(allowed)


def validate(model: type[M], data: dict[str, Any]) -> M:
    """Build ``model`` from ``data`` or raise an InputError naming the bad field."""
    if isinstance(data, dict):
        _model_bools(model, data)
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        field = ".".join(str(p) for p in err["loc"]) or model.__name__
        msg = err["msg"]
        union = _union_field(model, err["loc"])
        if union is not None:  # one line on the field and what it takes, not on pydantic's branch
            name, allowed = union
            raise InputError(name, f"expected {allowed}, got {err.get('input')!r}") from None
        if err["type"] == "extra_forbidden":
            msg = "unknown parameter"
        elif err["type"] == "value_error" and "error" in err.get("ctx", {}):
            msg = str(err["ctx"]["error"])  # a validator's own message, without pydantic's prefix
        raise InputError(field, msg) from None
