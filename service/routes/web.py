"""``GET /``: the page a machinist uses (plain HTML, CSS and JavaScript served from
``service/static``, no CDN: it works with no internet)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from fastapi import APIRouter
from starlette.responses import FileResponse

__all__ = ["STATIC_DIR", "router"]

#: The page's files, shipped as package data of ``pkmcheck_service``.
STATIC_DIR = Path(str(resources.files("pkmcheck_service").joinpath("static")))

router = APIRouter(include_in_schema=False)


@router.get("/")
async def index() -> FileResponse:
    """The page: choose or upload a program, pick a machine, validate, see what is wrong."""
    return FileResponse(STATIC_DIR / "index.html", media_type="text/html")
