"""The OpenAPI document as the app answers: every error is ``{"detail": "..."}``.

FastAPI documents its 422 as an array of validation errors; `app.errors` answers one line, so
the 422s point at `ErrorDetail` instead. The answers of `app.security` (400 Host, 401 token,
403 Origin, 413 body size) and the 400 of a body that cannot be decoded (not UTF-8, nested too
deep) are added to every operation they can come from, and the 503 and 507 of a storage fault
to every operation. Pairs and triples of numbers (pydantic's
`prefixItems` of identical items) are written with `items` and a fixed length: the same
constraint, read by more tools.
"""

from __future__ import annotations

from fastapi import FastAPI

from app.errors import ErrorDetail

_REF = {"$ref": "#/components/schemas/ErrorDetail"}
_ALWAYS = {
    "400": "Host is not a name of this server, or the body cannot be decoded",
    "401": "This server has a token and the request does not carry it",
}
# Any operation may meet a storage fault (app.storage: 503 unreadable, 507 disk full).
_STORAGE = {
    "503": "The database or the logs cannot be read or written",
    "507": "The disk is full (or the logs' quota would be passed)",
}
_STATE_CHANGING = {
    "403": "Sent by a page of another origin",
    "413": "The body is longer than this server accepts",
}
_METHODS = ("get", "post", "put", "patch", "delete")


def _error(description: str) -> dict:
    return {"description": description, "content": {"application/json": {"schema": _REF}}}


def _plain_tuples(node) -> None:
    """Rewrite ``prefixItems: [S, S, ...]`` (n equal items, no `items`) as ``items: S``."""
    if isinstance(node, dict):
        prefix = node.get("prefixItems")
        if prefix and "items" not in node and all(item == prefix[0] for item in prefix):
            del node["prefixItems"]
            node["items"] = prefix[0]
            node["minItems"] = node["maxItems"] = len(prefix)
        for value in node.values():
            _plain_tuples(value)
    elif isinstance(node, list):
        for value in node:
            _plain_tuples(value)


def truthful(schema: dict) -> dict:
    """`schema` with the error answers above and one-line 422s (changed in place)."""
    schemas = schema.setdefault("components", {}).setdefault("schemas", {})
    schemas.pop("HTTPValidationError", None)
    schemas.pop("ValidationError", None)
    schemas["ErrorDetail"] = ErrorDetail.model_json_schema()
    _plain_tuples(schema)
    for path in schema.get("paths", {}).values():
        for method in _METHODS:
            operation = path.get(method)
            if operation is None:
                continue
            responses = operation.setdefault("responses", {})
            if "422" in responses:
                responses["422"] = _error(responses["422"].get("description", "Bad input"))
            extra = {**_ALWAYS, **(_STATE_CHANGING if method != "get" else {}), **_STORAGE}
            for code, description in extra.items():
                responses.setdefault(code, _error(description))
    return schema


def install_openapi(app: FastAPI) -> None:
    """Make `app.openapi()` return the truthful document (built once)."""
    build = app.openapi

    def openapi() -> dict:
        if not getattr(app.state, "openapi_truthful", False):
            app.openapi_schema = truthful(build())
            app.state.openapi_truthful = True
        return app.openapi_schema or {}

    app.openapi = openapi  # type: ignore[method-assign]
