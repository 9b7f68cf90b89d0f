# Worker image: Python packages plus the compiled solver binaries; joins a Ray head.
FROM python:3.11-slim
RUN apt-get update && apt-get install -y --no-install-recommends g++ make cmake && rm -rf /var/lib/apt/lists/*
WORKDIR /opt/qdmapper
COPY pyproject.toml README.md Makefile ./
COPY mapf mapf
COPY workers workers
COPY services services
COPY api api
COPY solvers solvers
# Point PIP_EXTRA_INDEX_URL at a CPU-only torch wheel index to avoid the multi-GB CUDA build.
ARG PIP_EXTRA_INDEX_URL=""
RUN pip install --no-cache-dir torch==2.13.0 \
 && pip install --no-cache-dir -e . \
 && make solvers
# The head's token (compose secret) lets this node join; without it Ray refuses the node.
ENV RAY_AUTH_TOKEN_PATH=/run/secrets/ray_token QDMAPPER_SOLVER_DIR=/opt/qdmapper/solvers/build/bin
CMD ["sh", "-c", "ray start --address=${RAY_HEAD:-head:6379} --num-cpus=${NUM_CPUS:-2} --disable-usage-stats --block"]
