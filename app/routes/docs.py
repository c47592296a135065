"""``/docs`` (Swagger UI) and ``/redoc`` from the vendored npm dists in ``app/web/static/vendor`` (no
CDN: they work offline), and the OpenAPI document with a Bearer security scheme on every operation
that writes, so Swagger UI's "Authorize" sends the token."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html, get_swagger_ui_oauth2_redirect_html
from fastapi.openapi.utils import get_openapi
from fastapi.responses import HTMLResponse
from fastapi.routing import APIRouter

from app.web import STATIC_URL

router = APIRouter(include_in_schema=False)

SCHEME = "bearerAuth"
_VENDOR = f"{STATIC_URL}/vendor"


@router.get("/docs")
async def swagger_ui() -> HTMLResponse:
    """Swagger UI over ``/openapi.json``; the token given to "Authorize" is kept across reloads."""
    return get_swagger_ui_html(
        openapi_url="/openapi.json", title="taskkb API", oauth2_redirect_url="/docs/oauth2-redirect",
        swagger_js_url=f"{_VENDOR}/swagger-ui/swagger-ui-bundle.js",
        swagger_css_url=f"{_VENDOR}/swagger-ui/swagger-ui.css", swagger_favicon_url=f"{STATIC_URL}/favicon.svg",
        swagger_ui_parameters={"persistAuthorization": True, "validatorUrl": None, "tryItOutEnabled": True})


@router.get("/docs/oauth2-redirect")
async def swagger_ui_redirect() -> HTMLResponse:
    """Swagger UI's helper page (unused by the Bearer scheme, but its script asks for it)."""
    return get_swagger_ui_oauth2_redirect_html()


@router.get("/redoc")
async def redoc() -> HTMLResponse:
    """ReDoc over ``/openapi.json`` (no web fonts: the system's)."""
    return get_redoc_html(openapi_url="/openapi.json", title="taskkb API", redoc_js_url=f"{_VENDOR}/redoc/redoc.standalone.js",
                          redoc_favicon_url=f"{STATIC_URL}/favicon.svg", with_google_fonts=False)


# /sparql answers queries to anyone and updates only with the token: the token is optional there.
_OPTIONAL = {("/sparql", "get"), ("/sparql", "post")}


def bearer_openapi(app: FastAPI) -> Callable[[], dict[str, Any]]:
    """``app.openapi`` with a Bearer security scheme on the operations that write: those that
    document a 401 answer (``error_handlers.responses(401, ...)``, which every route behind
    ``require_token`` lists). Computed once, like FastAPI's own."""

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is not None:
            return app.openapi_schema
        doc = get_openapi(title=app.title, version=app.version, description=app.description,
                          routes=app.routes, tags=app.openapi_tags)
        doc.setdefault("components", {}).setdefault("securitySchemes", {})[SCHEME] = {
            "type": "http", "scheme": "bearer",
            "description": "the server's write token (`make serve` prints it; kept in `<data>/token`)"}
        for path, ops in doc.get("paths", {}).items():
            for method, op in ops.items():
                if isinstance(op, dict) and "401" in op.get("responses", {}):
                    op["security"] = [{SCHEME: []}, {}] if (path, method) in _OPTIONAL else [{SCHEME: []}]
        app.openapi_schema = doc
        return doc

    return openapi
