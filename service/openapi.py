"""OpenAPI documentation of the bodies the routes read themselves.

The program endpoints read JSON *or* a multipart form, and the kinematics endpoints hand
their raw body to a worker process, so FastAPI cannot infer their request bodies from
the signatures. :func:`request_body` writes the ``requestBody`` of such an operation and
:func:`install` adds the models it names to ``components.schemas``.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from pydantic import BaseModel
from pydantic.json_schema import models_json_schema

from .problems import Problem
from .schemas import (
    BatchForm,
    BatchRequest,
    FitForm,
    FitRequest,
    ForwardRequest,
    InverseRequest,
    ValidateForm,
    ValidateRequest,
)

__all__ = ["install", "request_body"]

_REF = "#/components/schemas/{model}"
_DOCUMENTED: tuple[type[BaseModel], ...] = (
    BatchRequest,
    BatchForm,
    ValidateRequest,
    ValidateForm,
    FitRequest,
    FitForm,
    InverseRequest,
    ForwardRequest,
    Problem,
)


def _ref(model: type[BaseModel]) -> dict[str, str]:
    return {"$ref": _REF.format(model=model.__name__)}


def request_body(
    json_model: type[BaseModel], form_model: type[BaseModel] | None = None
) -> dict[str, Any]:
    """``openapi_extra`` for an operation whose body is ``json_model`` (or a form)."""
    content: dict[str, Any] = {"application/json": {"schema": _ref(json_model)}}
    if form_model is not None:
        content["multipart/form-data"] = {"schema": _ref(form_model)}
    return {"requestBody": {"required": True, "content": content}}


def install(app: FastAPI) -> None:
    """Make ``app.openapi()`` include the schemas of the self-read bodies."""
    original = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is not None:
            return app.openapi_schema
        schema = original()
        _, defs = models_json_schema([(m, "validation") for m in _DOCUMENTED], ref_template=_REF)
        components = schema.setdefault("components", {}).setdefault("schemas", {})
        for name, definition in defs.get("$defs", {}).items():
            components.setdefault(name, definition)
        app.openapi_schema = schema
        return schema

    app.openapi = openapi  # type: ignore[method-assign]
