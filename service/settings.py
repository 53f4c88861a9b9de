"""Service settings, read from ``PKMCHECK_*`` environment variables (pydantic-settings).

Every setting has a default that makes ``pkmcheck serve`` work on a fresh machine; the
README's "Settings" table lists them. They are read once per process through
:func:`get_settings` (cached), so a test or a deployment changes them through the
environment of the process, never at run time.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Annotated

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

__all__ = ["Settings", "get_settings"]

MIB = 1024 * 1024


def _default_concurrency() -> int:
    # One worker process per core: validations are CPU-bound, more would only queue.
    return max(1, os.cpu_count() or 1)


class Settings(BaseSettings):
    """What an operator can tune, each as ``PKMCHECK_<NAME>``.

    Attributes
    ----------
    host, port
        Where ``pkmcheck serve`` listens (the command line overrides them).
    workers
        uvicorn worker processes (each has its own pool of validation processes).
    max_upload_bytes
        Largest request body accepted; beyond it the answer is 413, decided while the
        body is read.
    max_concurrent
        Validation processes per worker; one more simultaneous validation gets 503.
    request_timeout_s
        Longest a validation may run; past it the answer is 504 and its process is killed.
    api_keys
        Comma-separated keys; when any is set, ``/v1`` requires ``Authorization: Bearer
        KEY`` or ``X-API-Key: KEY``.
    machines_dir
        A folder of extra ``.json``/``.toml`` machine descriptions, served by file stem.
    max_points
        Most points (or joint pairs) one kinematics request may carry.
    retry_after_s
        The ``Retry-After`` a 503 advises, seconds.
    log_level
        uvicorn's log level.
    """

    model_config = SettingsConfigDict(env_prefix="PKMCHECK_", extra="ignore")

    host: str = "127.0.0.1"
    port: Annotated[int, Field(ge=0, le=65535)] = 8000
    workers: Annotated[int, Field(ge=1, le=64)] = 1
    max_upload_bytes: Annotated[int, Field(ge=1)] = 64 * MIB
    max_concurrent: Annotated[int, Field(ge=1, le=256)] = Field(
        default_factory=_default_concurrency
    )
    request_timeout_s: Annotated[float, Field(gt=0)] = 120.0
    api_keys: Annotated[tuple[str, ...], NoDecode, Field(repr=False)] = ()
    machines_dir: Path | None = None
    max_points: Annotated[int, Field(ge=1)] = 1_000_000
    retry_after_s: Annotated[int, Field(ge=1)] = 2
    log_level: str = "info"

    @field_validator("api_keys", mode="before")
    @classmethod
    def _split_keys(cls, value: object) -> object:
        # A comma-separated list is what an operator types in an environment variable;
        # JSON lists would be easy to get wrong in a shell.
        if isinstance(value, str):
            return tuple(key.strip() for key in value.split(",") if key.strip())
        return value

    @field_validator("machines_dir", mode="before")
    @classmethod
    def _empty_dir_is_none(cls, value: object) -> object:
        if isinstance(value, str) and not value.strip():
            return None
        return value


@functools.lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process's settings, read from the environment once."""
    return Settings()
