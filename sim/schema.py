"""Typed-model building blocks shared by scenario files and the backend's request bodies."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
NonPositive = Annotated[float, Field(le=0)]


def unit(u: str | dict[str, str]) -> dict[str, Any]:
    """A field's unit, as `Field(json_schema_extra=unit("m/s"))`: it shows in the JSON schema
    (the page labels fields with it) and in the backend's `GET /api/capabilities`. A field
    whose unit depends on the hover channel gives one per channel:
    `unit({"depth": "m/s", "heading": "rad/s"})`."""
    return {"unit": dict(u) if isinstance(u, dict) else u}


class Strict(BaseModel):
    """Unknown keys and non-finite numbers (NaN, ±inf) are errors; instances are immutable."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


def read_toml(path: Path, error: type[ValueError]) -> dict[str, Any]:
    """Parse a TOML file; unreadable files and syntax errors raise `error` naming the file."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None
