# procmem: the Zenoh router and the five pipeline services.
#
#   Docker:   docker compose up --build
#   Local:    procmem up                 (the same file; local differences live in x-procmem blocks)
#
# Services start consumers first (memory <- voting <- recognition <- segmentation <- capture), each
# once the one it feeds is healthy, so no frame is published before its subscriber is listening.
# `procmem up segmentation` therefore runs the whole pipeline without the camera (for replay).
# Variables: PROCMEM_SOURCE, PROCMEM_NAMESPACE, PROCMEM_QOS, PROCMEM_LOG, PROCMEM_PORT, PROCMEM_DB, and
# PROCMEM_PROTOCOL (local runs: tcp, or tls under `procmem up --secure DIR`).
name: procmem

# Local runs (procmem up): every service is a client of the router on the loopback interface.
x-procmem:
  connect: ${PROCMEM_PROTOCOL:-tcp}/127.0.0.1:${PROCMEM_PORT:-7447}
  environment:
    PROCMEM_CONNECT: ${PROCMEM_PROTOCOL:-tcp}/127.0.0.1:${PROCMEM_PORT:-7447}

x-environment: &environment
  PROCMEM_NAMESPACE: ${PROCMEM_NAMESPACE:-default}
  PROCMEM_CONNECT: tcp/router:7447
  PROCMEM_QOS: ${PROCMEM_QOS:-live}
  PROCMEM_LOG: ${PROCMEM_LOG:-info}

x-healthcheck: &healthcheck
  interval: 10s
  timeout: 5s
  retries: 3
  start_period: 60s
  start_interval: 1s

x-service: &service
  image: procmem:latest
  restart: on-failure
  stop_grace_period: 10s
  environment: *environment

services:
  router:
    image: procmem:latest
    build: .
    command: [procmem, run, router, --listen, tcp/0.0.0.0:7447]
    environment:
      <<: *environment
      PROCMEM_CONNECT: tcp/127.0.0.1:7447
    ports:
      - "127.0.0.1:${PROCMEM_PORT:-7447}:7447"
    healthcheck:
      <<: *healthcheck
      test: [CMD, procmem, health, router]
    restart: on-failure
    stop_grace_period: 5s
    x-procmem:
      command: [procmem, run, router, --listen, "${PROCMEM_PROTOCOL:-tcp}/127.0.0.1:${PROCMEM_PORT:-7447}"]

  memory:
    <<: *service
    command: [procmem, run, memory, --db, /data/procmem-memory.sqlite3]
    volumes:
      - memory-data:/data
    depends_on:
      router: {condition: service_healthy}
    healthcheck:
      <<: *healthcheck
      test: [CMD, procmem, health, memory]
    x-procmem:
      command: [procmem, run, memory, --db, "${PROCMEM_DB:-procmem-memory.sqlite3}"]

  voting:
    <<: *service
    command: [procmem, run, voting]
    depends_on:
      router: {condition: service_healthy}
      memory: {condition: service_healthy}
    healthcheck:
      <<: *healthcheck
      test: [CMD, procmem, health, voting]

  recognition:
    <<: *service
    command: [procmem, run, recognition]
    depends_on:
      router: {condition: service_healthy}
      voting: {condition: service_healthy}
    healthcheck:
      <<: *healthcheck
      test: [CMD, procmem, health, recognition]

  segmentation:
    <<: *service
    command: [procmem, run, segmentation]
    depends_on:
      router: {condition: service_healthy}
      recognition: {condition: service_healthy}
    healthcheck:
      <<: *healthcheck
      test: [CMD, procmem, health, segmentation]

  capture:
    <<: *service
    command: [procmem, run, capture, --source, "${PROCMEM_SOURCE:-sim:water-flower:1}"]
    depends_on:
      router: {condition: service_healthy}
      segmentation: {condition: service_healthy}
    healthcheck:
      <<: *healthcheck
      test: [CMD, procmem, health, capture]

volumes:
  memory-data: {}
