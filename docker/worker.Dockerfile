# Worker image: Python packages plus the compiled solver binaries; joins a Ray head.
FROM python:3.11-slim
RUN apt-get update && apt-get install -y --no-install-recommends g++ make cmake && rm -rf /var/lib/apt/lists/*
WORKDIR /opt/qdmapper
COPY pyproject.toml constraints.txt README.md Makefile ./
COPY mapf mapf
COPY workers workers
COPY services services
COPY api api
COPY solvers solvers
# Point PIP_EXTRA_INDEX_URL at a CPU-only torch wheel index to avoid the multi-GB CUDA build.
# The numba kernels are compiled into the image, as `make install` does, not by every container.
ARG PIP_EXTRA_INDEX_URL=""
RUN pip install --no-cache-dir -c constraints.txt torch==2.13.0 \
 && pip install --no-cache-dir -c constraints.txt -e . \
 && make solvers
# Ray, the service and every solver run as an unprivileged user (maps come from HTTP clients);
# the kernels are compiled as that user, so the caches sit where it can read and extend them.
RUN useradd --create-home --uid 1000 qdmapper && mkdir -p /data && chown -R qdmapper /opt/qdmapper /data
USER qdmapper
RUN python -m workers._precompile
# The head's token (compose secret) lets this node join; without it Ray refuses the node.
ENV RAY_AUTH_TOKEN_PATH=/run/secrets/ray_token QDMAPPER_SOLVER_DIR=/opt/qdmapper/solvers/build/bin
# Every port Ray opens is fixed (GCS 6379 on the head; 6380-6385 and workers 10002-10199 on each node),
# so a firewall can let the cluster's own nodes, and nobody else, reach them (see README).
CMD ["sh", "-c", "ray start --address=${RAY_HEAD:-head:6379} --node-manager-port=6380 --object-manager-port=6381 --dashboard-agent-grpc-port=6382 --dashboard-agent-listen-port=6383 --runtime-env-agent-port=6384 --metrics-export-port=6385 --min-worker-port=10002 --max-worker-port=10199 --num-cpus=${NUM_CPUS:-2} --disable-usage-stats --block"]
