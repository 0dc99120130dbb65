"""``procmem up [SERVICE ...]``: run compose.yaml's services as local processes, without Docker.

Services start in ``depends_on`` order; ``condition: service_healthy`` waits for the service's
liveliness token (``procmem health``), crashed services restart as ``restart:`` says, output is
prefixed per service, and SIGINT/SIGTERM stops everything in reverse start order.

Examples::

    procmem up                                   # router + the five services from ./compose.yaml
    procmem up memory                            # memory and what it depends on
    procmem up segmentation --dry-run            # print the plan: order, commands, conditions
    PROCMEM_SOURCE=mcap:recordings/cue/water-flower-cue1.mcap procmem up
    procmem up --abort-on-exit                   # CI: stop everything once any service exits
    PROCMEM_PORT=7450 procmem up -f deploy/compose.yaml
    procmem up --secure certs                    # mutual TLS + ACL with `procmem certs certs` (docs/deploy.md)
    procmem up -c zenoh.json5                    # every process (and the health watcher) with a Zenoh config
    procmem up --scale segmentation=2            # two segmentation replicas sharing the frames
    procmem up --cameras 2                       # two cameras' pipelines (cam1, cam2) through one router
    procmem up --camera left=realsense --camera right=mcap:recordings/cue/water-flower-cue1.mcap

With ``--secure DIR`` the router listens on ``tls/`` and every process uses its own certificate
from DIR (``$PROCMEM_SECURE`` and ``$PROCMEM_PROTOCOL=tls`` reach compose.yaml and the services);
``-c FILE`` reaches them as ``$PROCMEM_ZENOH_CONFIG``.

``--scale segmentation=N`` (or ``deploy.replicas: N`` in the compose file) runs N segmentation
processes, ``segmentation-1`` .. ``segmentation-N``: each takes every Nth frame, and recognition
puts their hypotheses back in frame order, so the outputs are those of one.

``--cameras K`` (namespaces cam1 .. camK, each capture reading ``$PROCMEM_SOURCE``) or
``--camera NS=SOURCE`` (repeated) runs one pipeline per camera in its own key namespace
``procmem/<NS>/...`` (processes ``NS/segmentation``, ...; memory database ``<db>-<NS>``), all
through the one router; naming a service starts it in every camera.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from procmem.errors import InputError


def register(sub: Any) -> None:
    p = sub.add_parser(
        "up",
        help="run compose.yaml's services as local processes",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("services", nargs="*", metavar="SERVICE", help="services to start (default: all)")
    p.add_argument("-f", "--file", default="compose.yaml", help="the compose file (default ./compose.yaml)")
    p.add_argument(
        "--abort-on-exit", action="store_true", help="stop everything when any service exits for good (CI)"
    )
    p.add_argument(
        "--timeout", type=float, default=60.0, metavar="S", help="seconds to wait for each service's health"
    )
    p.add_argument(
        "--dry-run", action="store_true", help="print the resolved start plan (order, commands) and exit"
    )
    p.add_argument(
        "--scale",
        action="append",
        default=[],
        metavar="SERVICE=N",
        help="run N replicas of SERVICE (segmentation only; overrides deploy.replicas)",
    )
    cams = p.add_mutually_exclusive_group()
    cams.add_argument(
        "--cameras", type=int, metavar="K", help="K cameras' pipelines (namespaces cam1 .. camK), one router"
    )
    cams.add_argument(
        "--camera",
        action="append",
        default=[],
        metavar="NS=SOURCE",
        help="a camera's pipeline in namespace NS with capture --source SOURCE (repeat for each camera)",
    )
    bus = p.add_mutually_exclusive_group()
    bus.add_argument(
        "--secure", metavar="DIR", help="a secured bus with the certificates of `procmem certs DIR`"
    )
    bus.add_argument("-c", "--zenoh-config", metavar="FILE", help="a Zenoh JSON5 config for every process")
    p.set_defaults(func=run)


def environment(args: argparse.Namespace) -> dict[str, str]:
    """This process's environment, with what ``--secure``/``--zenoh-config`` tell the services."""
    from procmem import settings

    if args.secure:
        from procmem.secure.config import check_deployment

        check_deployment(Path(args.secure))
    if args.zenoh_config and not Path(args.zenoh_config).is_file():
        raise InputError(f"--zenoh-config {args.zenoh_config}: no such file")
    return settings.launch_environment(
        settings.environment(), secure=args.secure, zenoh_config=args.zenoh_config
    )


def plan(args: argparse.Namespace) -> int:
    """What ``up`` would run, after interpolation and the x-procmem overrides."""
    import shlex

    from procmem.launcher import deployment, parse_cameras, parse_scale

    cameras = parse_cameras(args.cameras, args.camera)
    project = deployment(args.file, environment(args), parse_scale(args.scale), cameras)
    print(f"# {project.path} (health watched on {', '.join(project.connect)})")
    for name in project.selection(args.services or None):
        spec = project.services[name]
        after = ", ".join(f"{d} {c.removeprefix('service_')}" for d, c in spec.depends_on.items())
        print(f"{name}: {shlex.join(spec.argv)}" + (f"  [after {after}]" if after else ""))
    return 0


def run(args: argparse.Namespace) -> int:
    if args.dry_run:
        return plan(args)
    from procmem.bus import stop_on_signals
    from procmem.launcher import Launcher, parse_cameras, parse_scale

    scale, cameras = parse_scale(args.scale), parse_cameras(args.cameras, args.camera)
    interrupt = stop_on_signals()
    launcher = Launcher(
        args.file,
        args.services or None,
        environment(args),
        timeout_s=args.timeout,
        interrupt=interrupt,
        scale=scale,
        cameras=cameras,
    )
    try:
        launcher.start()
        if not interrupt.is_set():
            launcher.output.write(f"up: {', '.join(launcher.names)} running; Ctrl-C stops them")
        return launcher.wait(abort_on_exit=args.abort_on_exit)
    finally:
        launcher.stop()
