"""``GET /`` and ``GET /docs``: the page a machinist uses (plain HTML, CSS and JavaScript
served from ``service/static``) and the API's Swagger UI (its assets from the
swagger-ui-bundle package). No CDN: both work with no internet."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import swagger_ui_bundle
from fastapi import APIRouter
from fastapi.openapi.docs import get_swagger_ui_html
from starlette.responses import FileResponse, HTMLResponse

__all__ = ["STATIC_DIR", "SWAGGER_UI_DIR", "router"]

#: The page's files, shipped as package data of ``pkmcheck_service``.
STATIC_DIR = Path(str(resources.files("pkmcheck_service").joinpath("static")))
#: Swagger UI's JavaScript and CSS, mounted at ``/docs-assets``.
SWAGGER_UI_DIR = Path(swagger_ui_bundle.swagger_ui_path)

router = APIRouter(include_in_schema=False)


@router.get("/")
async def index() -> FileResponse:
    """The page: choose or upload a program, pick a machine, validate, see what is wrong."""
    return FileResponse(STATIC_DIR / "index.html", media_type="text/html")


@router.get("/docs")
async def docs() -> HTMLResponse:
    """Swagger UI on ``/openapi.json``, from local assets."""
    return get_swagger_ui_html(
        openapi_url="/openapi.json",
        title="pkmcheck API",
        swagger_js_url="/docs-assets/swagger-ui-bundle.js",
        swagger_css_url="/docs-assets/swagger-ui.css",
        swagger_favicon_url="/docs-assets/favicon-32x32.png",
    )
