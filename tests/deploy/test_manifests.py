"""deploy/'s Kubernetes manifests: valid against the Kubernetes schemas (offline, the
schemas kubernetes-validate ships), probing routes the service really serves, and
sized by the service's own memory budget."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import kubernetes_validate
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
DEPLOY = ROOT / "deploy"
#: The Kubernetes version the manifests are written for (docs/deploy.md says so).
KUBERNETES = "1.30.0"
#: What the service's pod holds beyond its validation processes, MiB (service.yaml's
#: comment states the sum).
HEADROOM_MIB = 512

Manifest = dict[str, Any]


def _documents() -> list[tuple[str, Manifest]]:
    docs = []
    for path in sorted(DEPLOY.glob("*.yaml")):
        for doc in yaml.safe_load_all(path.read_text(encoding="utf-8")):
            docs.append((path.name, doc))
    return docs


DOCUMENTS = _documents()


def _named(kind: str, name: str) -> Manifest:
    found = [d for _, d in DOCUMENTS if d["kind"] == kind and d["metadata"]["name"] == name]
    assert len(found) == 1, (kind, name)
    return found[0]


def _containers() -> Iterator[Manifest]:
    for _, doc in DOCUMENTS:
        if doc["kind"] == "Deployment":
            yield from doc["spec"]["template"]["spec"]["containers"]


def _mebibytes(quantity: str) -> int:
    number, unit = re.fullmatch(r"(\d+)(Mi|Gi)", quantity).groups()  # type: ignore[union-attr]
    return int(number) * (1024 if unit == "Gi" else 1)


def test_every_kind_is_there() -> None:
    kinds = sorted((d["kind"], d["metadata"]["name"]) for _, d in DOCUMENTS)
    assert kinds == [
        ("Deployment", "pkmcheck"), ("Deployment", "pkmcheck-dask-scheduler"),
        ("Deployment", "pkmcheck-dask-worker"), ("HorizontalPodAutoscaler", "pkmcheck"),
        ("Service", "pkmcheck"), ("Service", "pkmcheck-dask-scheduler"),
    ]


@pytest.mark.parametrize(("path", "doc"), DOCUMENTS,
                         ids=[f"{p}:{d['kind']}/{d['metadata']['name']}" for p, d in DOCUMENTS])
def test_valid_against_the_kubernetes_schema(path: str, doc: Manifest) -> None:
    # strict: a field the schema does not have is an error too (a typo is not ignored)
    kubernetes_validate.validate(doc, KUBERNETES, strict=True)


def test_a_wrong_manifest_is_refused() -> None:
    """The validation can fail: a probe without its port, a field the schema lacks."""
    broken = yaml.safe_load(yaml.safe_dump(_named("Deployment", "pkmcheck")))
    del broken["spec"]["template"]["spec"]["containers"][0]["readinessProbe"]["httpGet"]["port"]
    with pytest.raises(kubernetes_validate.ValidationError):
        kubernetes_validate.validate(broken, KUBERNETES, strict=True)
    typo = yaml.safe_load(yaml.safe_dump(_named("Service", "pkmcheck")))
    typo["spec"]["selecter"] = typo["spec"].pop("selector")
    with pytest.raises(kubernetes_validate.ValidationError):
        kubernetes_validate.validate(typo, KUBERNETES, strict=True)


def test_probes_ask_the_routes_the_service_serves() -> None:
    from pkmcheck_service.app import create_app
    from pkmcheck_service.routes import health

    # the app's own description of what it serves, and the handlers behind the paths
    paths = create_app().openapi()["paths"]
    assert "get" in paths["/readyz"] and "get" in paths["/healthz"]
    handlers = {route.path: route.endpoint for route in health.router.routes}  # type: ignore[attr-defined]
    assert handlers["/readyz"] is health.readyz and handlers["/healthz"] is health.healthz
    pod = _named("Deployment", "pkmcheck")["spec"]["template"]["spec"]
    (container,) = pod["containers"]
    ports = {p["name"]: p["containerPort"] for p in container["ports"]}
    assert container["readinessProbe"]["httpGet"] == {"path": "/readyz", "port": "http"}
    assert container["livenessProbe"]["httpGet"] == {"path": "/healthz", "port": "http"}
    env = {e["name"]: e["value"] for e in container["env"]}
    assert ports["http"] == int(env["PKMCHECK_PORT"])
    assert "EXPOSE 8000" in (ROOT / "Dockerfile").read_text(encoding="utf-8")


def test_resources_are_the_settings_budget(monkeypatch: pytest.MonkeyPatch) -> None:
    from pkmcheck_service.settings import Settings

    container = _named("Deployment", "pkmcheck")["spec"]["template"]["spec"]["containers"][0]
    for e in container["env"]:
        monkeypatch.setenv(e["name"], e["value"])
    settings = Settings()  # read from the environment, as the pod's process reads it
    processes = settings.workers * settings.max_concurrent
    budget = processes * settings.worker_memory_mb + HEADROOM_MIB
    res = container["resources"]
    assert _mebibytes(res["limits"]["memory"]) == budget
    assert res["requests"] == res["limits"]
    assert float(res["limits"]["cpu"]) == processes  # a core per validation process
    stated = (f"{settings.workers} worker × {settings.max_concurrent} processes × "
              f"{settings.worker_memory_mb} MiB + {HEADROOM_MIB} MiB headroom = {budget} MiB")
    assert stated in (DEPLOY / "service.yaml").read_text(encoding="utf-8")


def test_the_autoscaler_scales_the_service() -> None:
    hpa = _named("HorizontalPodAutoscaler", "pkmcheck")
    assert hpa["apiVersion"] == "autoscaling/v2"
    target = hpa["spec"]["scaleTargetRef"]
    deployment = _named(target["kind"], target["name"])
    assert deployment["metadata"]["name"] == "pkmcheck"
    assert 1 <= hpa["spec"]["minReplicas"] <= hpa["spec"]["maxReplicas"]
    container = deployment["spec"]["template"]["spec"]["containers"][0]
    assert "cpu" in container["resources"]["requests"]  # utilisation is of the request


def test_services_select_their_pods() -> None:
    for service, deployment in (("pkmcheck", "pkmcheck"),
                                ("pkmcheck-dask-scheduler", "pkmcheck-dask-scheduler")):
        svc = _named("Service", service)
        dep = _named("Deployment", deployment)
        labels = dep["spec"]["template"]["metadata"]["labels"]
        assert dep["spec"]["selector"]["matchLabels"] == svc["spec"]["selector"]
        assert svc["spec"]["selector"].items() <= labels.items()
        names = {p["name"] for c in dep["spec"]["template"]["spec"]["containers"]
                 for p in c["ports"]}
        assert {p["targetPort"] for p in svc["spec"]["ports"]} <= names


def test_dask_workers_reach_the_scheduler_within_their_memory() -> None:
    import dask.utils

    scheduler = _named("Service", "pkmcheck-dask-scheduler")
    port = next(p["port"] for p in scheduler["spec"]["ports"] if p["name"] == "scheduler")
    worker = _named("Deployment", "pkmcheck-dask-worker")["spec"]["template"]["spec"]
    (container,) = worker["containers"]
    args = container["args"]
    assert args[:3] == ["dask", "worker", f"tcp://pkmcheck-dask-scheduler:{port}"]
    dask_limit = dask.utils.parse_bytes(args[args.index("--memory-limit") + 1]) // (1 << 20)
    pod_limit = _mebibytes(container["resources"]["limits"]["memory"])
    assert pod_limit == dask_limit + HEADROOM_MIB
    assert f"{dask_limit} MiB + {HEADROOM_MIB} MiB headroom" in \
        (DEPLOY / "dask.yaml").read_text(encoding="utf-8")
    assert args[args.index("--nthreads") + 1] == "1"
    assert float(container["resources"]["limits"]["cpu"]) == 1


def test_one_image_everywhere() -> None:
    images = {c["image"] for c in _containers()}
    assert len(images) == 1
    (image,) = images
    import pkmcheck

    assert image == f"pkmcheck:{pkmcheck.__version__}"
