# syntax=docker/dockerfile:1
# The procmem image: compose.yaml runs every service from it.
#
#   docker build -t procmem:latest .                     # from python:3.11-slim
#   scripts/container-e2e                                # podman, from a base built offline (docs/deploy.md)
#
# BASE is any image with python3 (3.11+) and its venv module. A package index that needs a private
# CA is reached with the CA bundle passed as the build secret `pip-cert`:
#   podman build --secret id=pip-cert,src="$(pip config get global.cert)" ...
ARG BASE=python:3.11-slim
FROM ${BASE}
LABEL org.opencontainers.image.title=procmem

ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PATH=/opt/procmem/bin:$PATH

RUN python3 -m venv /opt/procmem
WORKDIR /app

# The dependencies and the build backend first, in a layer only a change of pyproject.toml rebuilds;
# then procmem itself without the index (no build isolation).
COPY pyproject.toml ./
RUN --mount=type=secret,id=pip-cert \
    if [ -f /run/secrets/pip-cert ]; then export PIP_CERT=/run/secrets/pip-cert; fi; \
    python3 -c "import tomllib; t = tomllib.load(open('pyproject.toml', 'rb')); \
print(*t['project']['dependencies'], *t['build-system']['requires'], sep='\n')" > /tmp/requirements.txt \
    && pip install -r /tmp/requirements.txt && rm /tmp/requirements.txt

COPY README.md compose.yaml ./
COPY services ./services
COPY schemas ./schemas
RUN pip install --no-deps --no-build-isolation . && rm -rf build
COPY recordings ./recordings

EXPOSE 7447
CMD ["procmem", "run", "router", "--listen", "tcp/0.0.0.0:7447"]
