# The procmem image for `docker compose up` (compose.yaml runs every service from it).
FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /app
COPY pyproject.toml README.md ./
COPY services ./services
COPY schemas ./schemas
RUN pip install .
COPY recordings ./recordings
COPY compose.yaml ./

EXPOSE 7447
CMD ["procmem", "run", "router", "--listen", "tcp/0.0.0.0:7447"]
