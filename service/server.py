"""Run the service with uvicorn: what ``pkmcheck serve`` calls once its options are read."""

from __future__ import annotations

import math

import uvicorn
from pydantic import ValidationError

from pkmcheck.errors import OptionError, from_validation_error

from .catalog import MachineCatalog
from .protocol import GuardedH11Protocol
from .settings import get_settings

__all__ = ["serve"]


def _setting_name(loc: tuple[str | int, ...]) -> str:
    """The environment variable of a setting: ``("max_points",)`` → ``PKMCHECK_MAX_POINTS``."""
    return "PKMCHECK_" + "_".join(str(p) for p in loc).upper()


def serve(host: str | None, port: int | None, workers: int | None) -> int:
    """Check the settings and the machine files, then serve until stopped.

    ``host``, ``port`` and ``workers`` override ``PKMCHECK_HOST``, ``PKMCHECK_PORT`` and
    ``PKMCHECK_WORKERS`` when given. A bad setting or machine file raises
    :class:`~pkmcheck.errors.OptionError` (a one-line error, exit status 2) before
    anything listens.
    """
    try:
        settings = get_settings()
    except ValidationError as exc:
        raise from_validation_error(exc, field=_setting_name) from None
    # Read the machine files now: a bad one is a one-line error here, not a trace at start-up.
    MachineCatalog(settings.machines_dir)
    for option, value in (("--port", port), ("--workers", workers)):
        if value is not None and value < (0 if option == "--port" else 1):
            raise OptionError(option, f"expected a positive number, got {value}")
    uvicorn.run(
        "pkmcheck_service.app:create_app",
        factory=True,
        host=host or settings.host,
        port=port if port is not None else settings.port,
        workers=workers or settings.workers,
        log_level=settings.log_level,
        # Behind a proxy the client's address comes in X-Forwarded-For; trust none by default.
        proxy_headers=False,
        http=GuardedH11Protocol,
        timeout_keep_alive=max(1, math.ceil(settings.keep_alive_timeout_s)),
        limit_concurrency=settings.max_connections,
        timeout_graceful_shutdown=math.ceil(settings.shutdown_timeout_s),
        # No "Server: uvicorn" banner: it tells an attacker the stack and its version.
        server_header=False,
    )
    return 0
