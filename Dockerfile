# The pkmcheck HTTP service, and the Dask scheduler and workers of deploy/dask.yaml (the
# image holds distributed). CI builds it on a local Debian base image
# (scripts/container-smoke.sh passes --build-arg BASE_IMAGE=...); anywhere else the
# default python:3.12-slim works as it is.
ARG BASE_IMAGE=python:3.12-slim

# --- build: the package and its compiled parts, in a virtual environment ----------------
FROM ${BASE_IMAGE} AS build

ENV PYTHONDONTWRITEBYTECODE=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_CACHE_DIR=1

# A C compiler for the word scan and the enclosures (src/pkmcheck/gcode/_wordscan.c,
# src/pkmcheck/validate/_enclose.c), and Python's headers
# where the image lacks them (Debian's python3 keeps them in python3-dev; the python:*
# images ship them). Only this stage has them: the image below copies the environment.
RUN apt-get update -qq \
    && apt-get install -y -qq --no-install-recommends gcc libc6-dev >/dev/null \
    && if [ ! -e "$(python3 -c 'import sysconfig; print(sysconfig.get_paths()["include"])')/Python.h" ]; then \
        apt-get install -y -qq --no-install-recommends python3-dev >/dev/null; fi \
    && rm -rf /var/lib/apt/lists/*

# A virtual environment: the image's system Python stays untouched (and Debian's
# refuses pip installs into it anyway).
RUN python3 -m venv /opt/pkmcheck
ENV PATH=/opt/pkmcheck/bin:$PATH

# Only what the package needs; a plain (non-editable) install, so the source tree can go.
WORKDIR /build
COPY pyproject.toml setup.py README.md ./
COPY src ./src
COPY service ./service
RUN pip install --upgrade pip setuptools wheel \
    && pip install . \
    && python3 -c "import pkmcheck, pkmcheck_service.app, pkmcheck.gcode._wordscan, pkmcheck.validate._enclose, pkmcheck.design.sweep, distributed"

# --- the service: the same base, the environment, no compiler ------------------------------
FROM ${BASE_IMAGE}

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PATH=/opt/pkmcheck/bin:$PATH

COPY --from=build /opt/pkmcheck /opt/pkmcheck
RUN python3 -c "import pkmcheck, pkmcheck_service.app, pkmcheck.gcode._wordscan, pkmcheck.validate._enclose, pkmcheck.design.sweep, distributed"

RUN useradd --system --uid 10001 --user-group --no-create-home --home-dir /nonexistent \
        --shell /usr/sbin/nologin pkmcheck
USER pkmcheck
WORKDIR /tmp

# matplotlib wants a writable config folder; /tmp is the only one the user has.
ENV MPLCONFIGDIR=/tmp/matplotlib \
    PKMCHECK_PORT=8000
EXPOSE 8000

HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python3", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4)"]

CMD ["pkmcheck", "serve", "--host", "0.0.0.0"]
