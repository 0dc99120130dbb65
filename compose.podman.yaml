# Podman 4.3 (Debian 12) with podman-compose:
#
#   podman-compose -f compose.yaml -f compose.podman.yaml up -d
#
# That podman has no --health-startup-interval (compose's start_interval) and runs no healthchecks
# without systemd, and podman-compose ignores `condition: service_healthy`: the healthchecks are
# dropped here, the services start in any order, and each waits for the router itself (docs/deploy.md).
services:
  router: {healthcheck: !reset null}
  memory: {healthcheck: !reset null}
  voting: {healthcheck: !reset null}
  recognition: {healthcheck: !reset null}
  segmentation: {healthcheck: !reset null}
  capture: {healthcheck: !reset null}
