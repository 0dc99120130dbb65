# The secured bus under a container engine: the router takes mutual TLS only, with the deny-by-default
# ACL of `procmem certs`. Each container holds its own key and the monitor's (its healthcheck, which
# may only see liveliness tokens), nothing else (docs/deploy.md, "A secured bus"):
#
#   procmem certs certs
#   PROCMEM_CERTS=$PWD/certs docker compose -f compose.yaml -f compose.secure.yaml up --build
#   PROCMEM_CERTS=$PWD/certs podman-compose -f compose.yaml -f compose.podman.yaml -f compose.secure.yaml up -d
#
# From the host, connect to tls/127.0.0.1:${PROCMEM_PORT:-7447} with an identity from the same folder,
# e.g. `procmem demo -e tls/127.0.0.1:7447 --secure certs` or an app with certs/app.json5.
x-secure: &secure
  PROCMEM_SECURE: /certs
  PROCMEM_CONNECT: tls/router:7447

services:
  router:
    command: [procmem, run, router, --secure, /certs, --listen, tls/0.0.0.0:7447]
    environment:
      <<: *secure
      PROCMEM_CONNECT: tls/127.0.0.1:7447
    volumes:
      - ${PROCMEM_CERTS:?set PROCMEM_CERTS to a folder made by procmem certs}/ca.pem:/certs/ca.pem:ro
      - ${PROCMEM_CERTS}/router.pem:/certs/router.pem:ro
      - ${PROCMEM_CERTS}/router.key:/certs/router.key:ro
      - ${PROCMEM_CERTS}/router.json5:/certs/router.json5:ro
      - ${PROCMEM_CERTS}/monitor.pem:/certs/monitor.pem:ro
      - ${PROCMEM_CERTS}/monitor.key:/certs/monitor.key:ro
      - ${PROCMEM_CERTS}/monitor.json5:/certs/monitor.json5:ro

  memory:
    environment: *secure
    volumes:
      - ${PROCMEM_CERTS}/ca.pem:/certs/ca.pem:ro
      - ${PROCMEM_CERTS}/memory.pem:/certs/memory.pem:ro
      - ${PROCMEM_CERTS}/memory.key:/certs/memory.key:ro
      - ${PROCMEM_CERTS}/memory.json5:/certs/memory.json5:ro
      - ${PROCMEM_CERTS}/monitor.pem:/certs/monitor.pem:ro
      - ${PROCMEM_CERTS}/monitor.key:/certs/monitor.key:ro
      - ${PROCMEM_CERTS}/monitor.json5:/certs/monitor.json5:ro

  voting:
    environment: *secure
    volumes:
      - ${PROCMEM_CERTS}/ca.pem:/certs/ca.pem:ro
      - ${PROCMEM_CERTS}/voting.pem:/certs/voting.pem:ro
      - ${PROCMEM_CERTS}/voting.key:/certs/voting.key:ro
      - ${PROCMEM_CERTS}/voting.json5:/certs/voting.json5:ro
      - ${PROCMEM_CERTS}/monitor.pem:/certs/monitor.pem:ro
      - ${PROCMEM_CERTS}/monitor.key:/certs/monitor.key:ro
      - ${PROCMEM_CERTS}/monitor.json5:/certs/monitor.json5:ro

  recognition:
    environment: *secure
    volumes:
      - ${PROCMEM_CERTS}/ca.pem:/certs/ca.pem:ro
      - ${PROCMEM_CERTS}/recognition.pem:/certs/recognition.pem:ro
      - ${PROCMEM_CERTS}/recognition.key:/certs/recognition.key:ro
      - ${PROCMEM_CERTS}/recognition.json5:/certs/recognition.json5:ro
      - ${PROCMEM_CERTS}/monitor.pem:/certs/monitor.pem:ro
      - ${PROCMEM_CERTS}/monitor.key:/certs/monitor.key:ro
      - ${PROCMEM_CERTS}/monitor.json5:/certs/monitor.json5:ro

  segmentation:
    environment: *secure
    volumes:
      - ${PROCMEM_CERTS}/ca.pem:/certs/ca.pem:ro
      - ${PROCMEM_CERTS}/segmentation.pem:/certs/segmentation.pem:ro
      - ${PROCMEM_CERTS}/segmentation.key:/certs/segmentation.key:ro
      - ${PROCMEM_CERTS}/segmentation.json5:/certs/segmentation.json5:ro
      - ${PROCMEM_CERTS}/monitor.pem:/certs/monitor.pem:ro
      - ${PROCMEM_CERTS}/monitor.key:/certs/monitor.key:ro
      - ${PROCMEM_CERTS}/monitor.json5:/certs/monitor.json5:ro

  capture:
    environment: *secure
    volumes:
      - ${PROCMEM_CERTS}/ca.pem:/certs/ca.pem:ro
      - ${PROCMEM_CERTS}/capture.pem:/certs/capture.pem:ro
      - ${PROCMEM_CERTS}/capture.key:/certs/capture.key:ro
      - ${PROCMEM_CERTS}/capture.json5:/certs/capture.json5:ro
      - ${PROCMEM_CERTS}/monitor.pem:/certs/monitor.pem:ro
      - ${PROCMEM_CERTS}/monitor.key:/certs/monitor.key:ro
      - ${PROCMEM_CERTS}/monitor.json5:/certs/monitor.json5:ro
