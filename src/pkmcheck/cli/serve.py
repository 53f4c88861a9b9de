"""``pkmcheck serve``: run the HTTP service (the ``pkmcheck_service`` package) with uvicorn."""

from __future__ import annotations

import argparse

from pkmcheck.cli.common import Subparsers

__all__ = ["add_commands"]


def _run_serve(args: argparse.Namespace) -> int:
    # Imported here: the other commands must not pay for the web stack.
    from pkmcheck_service.server import serve

    result: int = serve(args.host, args.port, args.workers)
    return result


def add_commands(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """Register ``serve``."""
    serve = sub.add_parser(
        "serve",
        help="run the HTTP service (settings: PKMCHECK_* environment variables)",
        description="Run the pkmcheck HTTP service with uvicorn. Options override the "
        "PKMCHECK_HOST, PKMCHECK_PORT and PKMCHECK_WORKERS settings; the other settings "
        "are read from the environment (see docs/api.md, Settings).",
    )
    serve.add_argument("--host", help="address to listen on (default 127.0.0.1)")
    serve.add_argument("--port", type=int, help="port to listen on (default 8000)")
    serve.add_argument("--workers", type=int, help="uvicorn worker processes (default 1)")
    serve.set_defaults(handler=_run_serve)
