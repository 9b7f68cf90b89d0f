"""Connecting to Ray: a local cluster by default, or an existing one by address."""

import logging

import ray

from services._settings import Settings

_LOG = logging.getLogger("qdmapper.cluster")
_OBJECT_STORE_BYTES = 512 * 1024**2


def ensure_ray(settings: Settings) -> None:
    """Start or join Ray once per process.

    Ray's token authentication stays as Ray sets it: a new local cluster makes a token
    (``~/.ray/auth_token``) that its own workers share; joining a cluster needs that
    cluster's token (``RAY_AUTH_TOKEN_PATH`` or ``~/.ray/auth_token``). A user who sets
    ``RAY_AUTH_MODE`` sets it for Ray itself; nothing here changes it.
    """
    if ray.is_initialized():
        return
    if settings.ray_address:
        _LOG.info("joining Ray cluster at %s", settings.ray_address)
        ray.init(address=settings.ray_address, include_dashboard=False, log_to_driver=False)
        return
    _LOG.info("starting a local Ray with %d CPUs", settings.num_cpus)
    ray.init(
        # "local": always a new cluster of our own; without it Ray attaches to any
        # `ray start` cluster it finds on the machine.
        address="local",
        num_cpus=settings.num_cpus,
        include_dashboard=False,
        object_store_memory=_OBJECT_STORE_BYTES,
        log_to_driver=False,
    )
