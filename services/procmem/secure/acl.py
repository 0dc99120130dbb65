"""Who may do what on the bus: grants per identity, and the router's deny-by-default ACL from them.

A service's grants come from what its class declares (``inputs``, ``outputs``, ``queryable``) plus
what every service does (publish and serve its ack, hold its liveliness token), so the ACL cannot
drift from the code. Zenoh's router checks each message where it enters (ingress) or leaves
(egress) the router; every verb below lists the (message, flow) pairs it takes, as checked against
eclipse-zenoh 1.10 on a real router (docs/deploy.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

from procmem.services import service_class
from procmem.wire import keys

Verb = Literal["publish", "subscribe", "serve", "query", "token", "watch"]
Grants = Mapping[Verb, tuple[str, ...]]
"""Key expressions (absolute) per verb."""

MESSAGES: dict[Verb, tuple[tuple[str, str], ...]] = {
    "publish": (("put", "ingress"), ("declare_subscriber", "egress")),
    "subscribe": (("declare_subscriber", "ingress"), ("put", "egress")),
    "serve": (("declare_queryable", "ingress"), ("query", "egress"), ("reply", "ingress")),
    "query": (("query", "ingress"), ("reply", "egress")),
    "token": (("liveliness_token", "ingress"),),
    "watch": (
        ("liveliness_query", "ingress"),
        ("declare_liveliness_subscriber", "ingress"),
        ("liveliness_token", "egress"),
    ),
}
"""The Zenoh ACL messages and flows each verb needs. A subscriber receives on egress ``put``; a
declared publisher learns of its subscribers on egress ``declare_subscriber`` and, without it,
drops every put before it leaves (Zenoh's write-side filtering)."""

SOURCE = "capture"
"""The camera's identity; ``procmem replay`` plays the camera, so it uses it too (lockstep reads acks)."""
MONITOR = "monitor"
"""Sees liveliness tokens only: ``procmem health`` and the launcher's health watcher."""
DEFAULT_APP = "app"
ROUTER = "router"
ANY_NAMESPACE = "*"


def _key(namespace: str, suffix: str) -> str:
    return f"{keys.ROOT}/{namespace}/{suffix}"


def service_grants(name: str, namespace: str = ANY_NAMESPACE) -> Grants:
    """What pipeline service ``name`` may do: its declared keys, its ack and its token."""
    cls = service_class(name)
    ack, alive = keys.ack_key(namespace, name), keys.alive_key(namespace, name)
    return {
        "publish": (*(t.key(namespace) for t in cls.outputs), ack),
        "subscribe": tuple(_key(namespace, s) for s in cls.inputs),
        "serve": (ack, *((_key(namespace, cls.queryable),) if cls.queryable else ())),
        "token": (alive,),
    }


def source_grants(namespace: str = ANY_NAMESPACE) -> Grants:
    """The camera (or a replay standing in for it): frames and marks out, the acks and tokens in."""
    acks = keys.ack_key(namespace, "*")
    return {
        "publish": tuple(t.key(namespace) for t in service_class(SOURCE).outputs),
        "subscribe": (acks,),
        "query": (acks,),
        "token": (keys.alive_key(namespace, SOURCE),),
        "watch": (keys.alive_key(namespace, "*"),),
    }


def app_grants(namespace: str = ANY_NAMESPACE) -> Grants:
    """An app: recognised tasks and learned procedures in, memory queries out; nothing else."""
    return {
        "subscribe": (keys.TASK_RECOGNIZED.key(namespace), keys.PROCEDURE_LEARNED.key(namespace)),
        "query": (keys.memory_key(namespace),),
    }


def monitor_grants(namespace: str = ANY_NAMESPACE) -> Grants:
    return {"watch": (keys.alive_key(namespace, "*"),)}


def deployment_grants(apps: tuple[str, ...], namespace: str = ANY_NAMESPACE) -> dict[str, Grants]:
    """Every client identity of a deployment and its grants (the router needs none: it is the ACL)."""
    grants: dict[str, Grants] = {SOURCE: source_grants(namespace)}
    for name in keys.SERVICES:
        if name != SOURCE:
            grants[name] = service_grants(name, namespace)
    grants[MONITOR] = monitor_grants(namespace)
    for app in apps:
        grants[app] = app_grants(namespace)
    return grants


def _with_subscriptions(published: tuple[str, ...], grants: Mapping[str, Grants]) -> tuple[str, ...]:
    """``published`` and every subscription of the deployment that intersects it.

    A publisher sees a subscriber's declaration only if a rule includes the *subscriber's* key
    expression (memory's ``execution/**`` is not within voting's ``execution``).
    """
    import zenoh

    subscriptions = sorted({e for g in grants.values() for e in g.get("subscribe", ())} - set(published))
    wanted = [zenoh.KeyExpr(e) for e in published]
    return (*published, *(e for e in subscriptions if any(zenoh.KeyExpr(e).intersects(w) for w in wanted)))


def access_control(grants: Mapping[str, Grants]) -> dict[str, Any]:
    """Zenoh's ``access_control`` block: deny by default, one subject per certificate common name."""
    rules: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for identity, verbs in grants.items():
        ids = []
        for verb, exprs in verbs.items():
            if not exprs:
                continue
            for message, flow in MESSAGES[verb]:
                rule_id = f"{identity}:{verb}:{message}:{flow}"
                learns = (message, flow) == ("declare_subscriber", "egress")
                rules.append(
                    {
                        "id": rule_id,
                        "messages": [message],
                        "flows": [flow],
                        "permission": "allow",
                        "key_exprs": list(_with_subscriptions(exprs, grants) if learns else exprs),
                    }
                )
                ids.append(rule_id)
        policies.append({"rules": ids, "subjects": [identity]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": [{"id": identity, "cert_common_names": [identity]} for identity in grants],
        "policies": policies,
    }
