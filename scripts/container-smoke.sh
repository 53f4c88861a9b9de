#!/usr/bin/env bash
# Build the service image from the Dockerfile, run it on loopback and probe it.
#
# There is no Docker engine here; Debian's podman works offline. Steps:
#   1. install podman, buildah, runc and debootstrap (if missing);
#   2. build a local base image: debootstrap bookworm (minbase, python3 python3-venv
#      python3-pip ca-certificates) from the mirror apt is configured with, plus the
#      host's extra CA certificates so that pip reaches the package index through this
#      network; import it (rebuilt in CI and with PKMCHECK_SMOKE_REBUILD_BASE=1, else
#      reused from an earlier run);
#   3. build the Dockerfile with --build-arg BASE_IMAGE=<that image>;
#   4. run it on a free loopback port, wait for /healthz, post a sample and check the
#      report, run the image's HEALTHCHECK; remove the container by its id.
# Two host quirks are handled in a containers.conf passed through CONTAINERS_CONF
# (nothing in /etc is changed): crun cannot start containers on this host's cgroup
# layout, so runc is the runtime; root cannot raise rlimits, so default_ulimits are set.
set -euo pipefail
cd "$(dirname "$0")/.."

started=$(date +%s)
say() { echo "== container-smoke [$(($(date +%s) - started)) s] $*"; }

need=()
for tool in podman buildah runc debootstrap; do
    command -v "$tool" >/dev/null 2>&1 || need+=("$tool")
done
if ((${#need[@]})); then
    say "installing ${need[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends podman buildah runc debootstrap uidmap \
        >/dev/null
fi

work=$(mktemp -d /tmp/pkmcheck-smoke.XXXXXX)
cid=""
cleanup() {
    if [[ -n "$cid" ]]; then
        podman rm --force --time 5 "$cid" >/dev/null 2>>"$work/podman.log" || true
    fi
    rm -rf "$work"
}
trap cleanup EXIT

cat >"$work/containers.conf" <<'CONF'
[containers]
default_ulimits = ["nofile=20000:20000", "nproc=32768:32768"]

[engine]
runtime = "runc"
CONF
export CONTAINERS_CONF="$work/containers.conf"

# The Debian mirror apt already uses (deb822 .sources or one-line sources.list).
mirror=$(python3 - <<'PY'
import glob, re
found = None
for path in sorted(glob.glob("/etc/apt/sources.list.d/*.sources")):
    for stanza in re.split(r"\n\s*\n", open(path, encoding="utf-8").read()):
        fields = {}
        for line in stanza.splitlines():
            if line.startswith("#") or ":" not in line:
                continue
            key, _, value = line.partition(":")
            fields[key.strip().lower()] = value.split()
        if "bookworm" in fields.get("suites", []) and "main" in fields.get("components", []):
            found = found or fields["uris"][0]
for path in ["/etc/apt/sources.list", *sorted(glob.glob("/etc/apt/sources.list.d/*.list"))]:
    try:
        lines = open(path, encoding="utf-8").read().splitlines()
    except OSError:
        continue
    for line in lines:
        words = re.sub(r"\[[^]]*\]", "", line).split()
        if len(words) >= 4 and words[0] == "deb" and words[2] == "bookworm" and "main" in words[3:]:
            found = found or words[1]
print(found or "")
PY
)
if [[ -z "$mirror" ]]; then
    echo "container-smoke: no bookworm main mirror found in apt's sources" >&2
    exit 1
fi

base=localhost/pkmcheck-base:bookworm
# CI always builds it afresh (what a new machine does); a developer's rerun reuses it.
if [[ "${CI:-}" == true || "${PKMCHECK_SMOKE_REBUILD_BASE:-0}" == 1 ]] \
    || ! podman image exists "$base"; then
    say "debootstrap bookworm from $mirror"
    rootfs="$work/rootfs"
    debootstrap --variant=minbase --include=python3,python3-venv,python3-pip,ca-certificates \
        bookworm "$rootfs" "$mirror" >"$work/debootstrap.log" 2>&1 \
        || { tail -20 "$work/debootstrap.log" >&2; exit 1; }
    if compgen -G "/usr/local/share/ca-certificates/*.crt" >/dev/null; then
        cp /usr/local/share/ca-certificates/*.crt "$rootfs/usr/local/share/ca-certificates/"
    fi
    chroot "$rootfs" update-ca-certificates >/dev/null 2>&1
    rm -rf "$rootfs"/var/lib/apt/lists/* "$rootfs"/var/cache/apt/archives/*.deb
    say "importing $base"
    tar -C "$rootfs" -c . | podman import --quiet \
        --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
        --change 'ENV PIP_CERT=/etc/ssl/certs/ca-certificates.crt' \
        --change 'ENV SSL_CERT_FILE=/etc/ssl/certs/ca-certificates.crt' \
        --change 'CMD ["/bin/bash"]' \
        - "$base" >/dev/null
    rm -rf "$rootfs"
else
    say "reusing $base"
fi

image=localhost/pkmcheck:smoke
say "building $image"
# --format docker keeps the HEALTHCHECK (the OCI format has none); host networking for
# pip, as the build needs nothing else from the network.
podman build --quiet --format docker --network host --build-arg "BASE_IMAGE=$base" \
    --tag "$image" . >"$work/build.log" 2>&1 || { tail -40 "$work/build.log" >&2; exit 1; }

port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
say "running $image on 127.0.0.1:$port"
# No systemd here to time the HEALTHCHECK (podman complains of it on stderr, kept in a
# log): it is run by hand below instead.
cid=$(podman run --detach --publish "127.0.0.1:$port:8000" "$image" 2>>"$work/podman.log") \
    || { cat "$work/podman.log" >&2; exit 1; }

url="http://127.0.0.1:$port"
for _ in $(seq 1 120); do
    if curl -fsS "$url/readyz" >/dev/null 2>&1; then
        break
    fi
    if [[ "$(podman inspect --format '{{.State.Running}}' "$cid")" != true ]]; then
        podman logs "$cid" >&2 || true
        echo "container-smoke: the container stopped" >&2
        exit 1
    fi
    sleep 1
done
curl -fsS "$url/readyz" >/dev/null || { podman logs "$cid" >&2; exit 1; }

say "probing"
curl -fsS "$url/healthz"
echo
user=$(podman exec "$cid" id -un)
[[ "$user" == pkmcheck ]] || { echo "container-smoke: runs as $user, not pkmcheck" >&2; exit 1; }

check_report() {  # FILE EXPECTED_OK EXPECTED_KIND
    curl -fsS -F "program=@samples/$1" -F "tools=@samples/tools.tbl" -F machine=isotropic \
        "$url/v1/validate" >"$work/report.json"
    python3 - "$work/report.json" "$2" "$3" <<'PY'
import json, sys
report = json.load(open(sys.argv[1]))
expected_ok = sys.argv[2] == "true"
assert report["ok"] is expected_ok, report["ok"]
kinds = sorted({v["kind"] for v in report["violations"]})
assert kinds == ([sys.argv[3]] if sys.argv[3] else []), kinds
print(f"  {report['machine']['name']}: ok={report['ok']} violations={kinds} "
      f"lines={report['program']['lines']} motions={report['program']['motions']}")
PY
}
check_report pocket-mm.ngc true ""
check_report line-dips-out.ngc false joint_limit

# A refused line is an error of the report on /v1/validate; the trajectory refuses it.
curl -fsS -F program=@samples/syntax-error.ngc "$url/v1/validate" >"$work/refused.json"
python3 - "$work/refused.json" <<'PY'
import json, sys
report = json.load(open(sys.argv[1]))
assert report["ok"] is False, report["ok"]
assert [(r["line"], r["column"]) for r in report["refused"]] == [(5, 8)], report["refused"]
print("  syntax-error.ngc: report with line 5, column 8 refused")
PY
status=$(curl -s -o /dev/null -w '%{http_code}' -F program=@samples/syntax-error.ngc "$url/v1/trajectory")
[[ "$status" == 422 ]] || { echo "container-smoke: syntax error's trajectory answered $status" >&2; exit 1; }
echo "  syntax-error.ngc trajectory: 422"

if podman healthcheck run "$cid" >/dev/null 2>&1; then
    echo "  HEALTHCHECK: healthy"
else
    echo "container-smoke: the image's HEALTHCHECK failed" >&2
    exit 1
fi

podman rm --force --time 5 "$cid" >/dev/null 2>>"$work/podman.log"
cid=""
# Earlier builds of the image, now untagged, would pile up run after run.
podman image prune --force >/dev/null 2>>"$work/podman.log" || true
say "passed"
