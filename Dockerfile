# The pkmcheck HTTP service. CI builds it on a local Debian base image
# (scripts/container-smoke.sh passes --build-arg BASE_IMAGE=...); anywhere else the
# default python:3.12-slim works as it is.
ARG BASE_IMAGE=python:3.12-slim
FROM ${BASE_IMAGE}

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_CACHE_DIR=1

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
    && cd / && rm -rf /build \
    && python3 -c "import pkmcheck, pkmcheck_service.app"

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
