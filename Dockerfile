# The drilltwin live service in one image: REST, OpenAPI docs and the rig-floor page on 8000,
# the 3-D view (Viser) on 8080. With no arguments it runs S3 with full noise. It listens on all
# interfaces, so control actions need a token: pass one with -e DRILLTWIN_TOKEN=..., or read the
# one it generates from `docker logs` (the display and every GET stay open, read-only).
#   docker build -t drilltwin .
#   docker run --rm -p 8000:8000 -p 8080:8080 -e DRILLTWIN_TOKEN=secret drilltwin
#
# Offline builds (no registry, no PyPI inside the build): make a base image from Debian's
# packages and a wheelhouse of the dependencies on the host, then build from both:
#   .ci/docker-base-image local/bookworm-python:3.11
#   python3 -m pip wheel -w wheelhouse setuptools wheel $(python3 -c "import tomllib; \
#     print(' '.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']))")
#   docker build --build-arg BASE_IMAGE=local/bookworm-python:3.11 -t drilltwin .
ARG BASE_IMAGE=python:3.11-slim

# The sources, the dependency list taken from pyproject.toml, and the wheels when given: the
# dependency layer below then depends on the list and the wheels only (a change of the code or
# of pyproject.toml's other settings rebuilds only the application layer).
FROM ${BASE_IMAGE} AS source
COPY . /build/
RUN set -eu; mkdir -p /deps; \
    python3 -c "import tomllib; print('\n'.join(tomllib.load(open('/build/pyproject.toml', 'rb'))['project']['dependencies']))" > /deps/requirements.txt; \
    if [ -d /build/wheelhouse ]; then mv /build/wheelhouse/*.whl /deps/ 2>/dev/null || true; fi; \
    rm -rf /build/wheelhouse /build/Dockerfile

FROM ${BASE_IMAGE}
# Settings and metadata first: each instruction is cheap here, before the large layers.
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    MPLCONFIGDIR=/tmp/matplotlib \
    PATH=/opt/venv/bin:$PATH
RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin drilltwin
WORKDIR /home/drilltwin
EXPOSE 8000 8080
HEALTHCHECK --interval=5s --timeout=5s --start-period=60s --retries=3 \
  CMD ["python3", "-c", "import json, sys, urllib.request; h = json.load(urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4)); sys.exit(0 if h['status'] == 'ok' else 1)"]
ENTRYPOINT ["drilltwin", "serve", "--host", "0.0.0.0", "--port", "8000", "--viser-port", "8080"]
CMD []

# The dependencies (their own layer). With wheels in the build context's wheelhouse/, pip
# installs from them alone (no network); without, it downloads from PyPI.
COPY --from=source /deps /deps
RUN set -eu; python3 -m venv /opt/venv; \
    if ls /deps/*.whl >/dev/null 2>&1; then set -- --no-index --find-links /deps; fi; \
    pip install "$@" "setuptools>=68" wheel -r /deps/requirements.txt; \
    rm -rf /deps

# The application (a regular install: the page and the scenarios go to /opt/venv/share/drilltwin)
COPY --from=source /build /build
RUN pip install --no-deps --no-build-isolation /build && rm -rf /build

USER drilltwin
