"""Prometheus metrics of one service process (``GET /metrics``, text format 0.0.4).

Each application gets its own registry (no module-level collector), so two apps in one
process (tests) do not share counts. With ``PKMCHECK_WORKERS > 1`` each uvicorn worker
counts its own requests: scrape them through a load balancer that sums, or run one
worker per container.
"""

from __future__ import annotations

from collections.abc import Mapping

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, generate_latest
from prometheus_client.exposition import CONTENT_TYPE_LATEST

__all__ = ["CONTENT_TYPE", "Metrics"]

CONTENT_TYPE = CONTENT_TYPE_LATEST

#: Latency buckets, s: health probes answer in a millisecond, big programs take seconds.
_BUCKETS = (0.001, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120)


class Metrics:
    """The service's counters, histograms and gauges, in a private registry."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry(auto_describe=True)
        self.requests = Counter(
            "pkmcheck_http_requests",
            "HTTP requests answered, by route template, method and status.",
            ("route", "method", "status"),
            registry=self.registry,
        )
        self.latency = Histogram(
            "pkmcheck_http_request_duration_seconds",
            "Time from the request's arrival to the end of its answer, seconds.",
            ("route", "method", "status"),
            buckets=_BUCKETS,
            registry=self.registry,
        )
        self.programs = Counter(
            "pkmcheck_programs_validated",
            "Programs interpreted and validated, by outcome (ok: no error-severity violation; "
            "no_motion: nothing to check).",
            ("outcome",),
            registry=self.registry,
        )
        self.lines = Counter(
            "pkmcheck_program_lines_validated",
            "Source lines of the programs validated.",
            registry=self.registry,
        )
        self.violations = Counter(
            "pkmcheck_violations",
            "Violations reported, by kind.",
            ("kind",),
            registry=self.registry,
        )
        self.inline = Counter(
            "pkmcheck_inline_validations",
            "Validations answered in the server process without a worker process "
            "(small programs on an idle service, PKMCHECK_INLINE_MAX_BYTES).",
            registry=self.registry,
        )
        self.in_progress = Gauge(
            "pkmcheck_jobs_in_progress",
            "Computations running in the worker processes now.",
            registry=self.registry,
        )
        self.rejected = Counter(
            "pkmcheck_jobs_rejected",
            "Computations refused or stopped, by reason (busy: 503, timeout: 504).",
            ("reason",),
            registry=self.registry,
        )

    def observe_request(self, route: str, method: str, status: int, seconds: float) -> None:
        """Count one answered request and its latency."""
        labels = (route, method, str(status))
        self.requests.labels(*labels).inc()
        self.latency.labels(*labels).observe(seconds)

    def observe_program(
        self, ok: bool, lines: int, by_kind: Mapping[str, int], *, motions: bool = True
    ) -> None:
        """Count one validated program, its lines and its violations by kind (a program
        without ``motions`` is neither ok nor one with violations)."""
        self.programs.labels("ok" if ok else "violations" if motions else "no_motion").inc()
        self.lines.inc(lines)
        for kind, count in by_kind.items():
            self.violations.labels(kind).inc(count)

    def exposition(self) -> bytes:
        """The registry in the Prometheus text format."""
        return generate_latest(self.registry)
