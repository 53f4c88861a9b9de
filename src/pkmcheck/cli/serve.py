"""``pkmcheck serve``: run the HTTP service with uvicorn."""

from __future__ import annotations

import argparse

from pkmcheck.cli.common import Subparsers
from pkmcheck.errors import OptionError

__all__ = ["add_commands"]


def _run_serve(args: argparse.Namespace) -> int:
    # Imported here: the other commands must not pay for the web stack.
    import uvicorn
    from pydantic import ValidationError
    from service.catalog import MachineCatalog
    from service.settings import get_settings

    try:
        settings = get_settings()
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        name = "PKMCHECK_" + "_".join(str(p) for p in first["loc"]).upper()
        raise OptionError(name, str(first["msg"])) from None
    # Read the machine files now: a bad one is a one-line error here, not a trace at start-up.
    MachineCatalog(settings.machines_dir)
    for option, value in (("--port", args.port), ("--workers", args.workers)):
        if value is not None and value < (0 if option == "--port" else 1):
            raise OptionError(option, f"expected a positive number, got {value}")
    uvicorn.run(
        "service.app:create_app",
        factory=True,
        host=args.host or settings.host,
        port=args.port if args.port is not None else settings.port,
        workers=args.workers or settings.workers,
        log_level=settings.log_level,
        # Behind a proxy the client's address comes in X-Forwarded-For; trust none by default.
        proxy_headers=False,
    )
    return 0


def add_commands(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """Register ``serve``."""
    serve = sub.add_parser(
        "serve",
        help="run the HTTP service (settings: PKMCHECK_* environment variables)",
        description="Run the pkmcheck HTTP service with uvicorn. Options override the "
        "PKMCHECK_HOST, PKMCHECK_PORT and PKMCHECK_WORKERS settings; the other settings "
        "are read from the environment (see the README).",
    )
    serve.add_argument("--host", help="address to listen on (default 127.0.0.1)")
    serve.add_argument("--port", type=int, help="port to listen on (default 8000)")
    serve.add_argument("--workers", type=int, help="uvicorn worker processes (default 1)")
    serve.set_defaults(handler=_run_serve)
