"""Strict validation of scenario parameters.

Parameters are pydantic models that forbid unknown keys, so a misspelt option is an error rather
than a silently ignored default. :func:`validate` turns pydantic's report into one
:class:`InputError` naming the first offending field.
"""

from __future__ import annotations

from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError

from marsbullet.core.errors import InputError

M = TypeVar("M", bound=BaseModel)


class StrictModel(BaseModel):
    """Base for every parameter set: unknown keys are rejected, values are not coerced loosely,
    and numbers are finite (NaN and infinity are errors: "unlimited" is spelt None)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def validate(model: type[M], data: dict[str, Any]) -> M:
    """Build ``model`` from ``data`` or raise an InputError naming the bad field."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        field = ".".join(str(p) for p in err["loc"]) or model.__name__
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown parameter"
        elif err["type"] == "value_error" and "error" in err.get("ctx", {}):
            msg = str(err["ctx"]["error"])  # a validator's own message, without pydantic's prefix
        raise InputError(field, msg) from None
