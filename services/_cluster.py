"""Connecting to Ray: a local cluster by default, or an existing one by address."""

import logging
import os

import ray

from services._settings import Settings

_LOG = logging.getLogger("qdmapper.cluster")
_OBJECT_STORE_BYTES = 512 * 1024**2


def ensure_ray(settings: Settings) -> None:
    """Start or join Ray once per process.

    Authentication must be set the same way everywhere (see the Ray notes): local
    clusters run with ``RAY_AUTH_MODE=disabled`` unless the environment says otherwise.
    """
    if ray.is_initialized():
        return
    os.environ.setdefault("RAY_AUTH_MODE", "disabled")
    if settings.ray_address:
        _LOG.info("joining Ray cluster at %s", settings.ray_address)
        ray.init(address=settings.ray_address, include_dashboard=False, log_to_driver=False)
        return
    _LOG.info("starting a local Ray with %d CPUs", settings.num_cpus)
    ray.init(
        num_cpus=settings.num_cpus,
        include_dashboard=False,
        object_store_memory=_OBJECT_STORE_BYTES,
        log_to_driver=False,
        # Workers must import the project's packages from wherever the coordinator runs.
        runtime_env={"env_vars": {"RAY_AUTH_MODE": os.environ["RAY_AUTH_MODE"]}},
    )
