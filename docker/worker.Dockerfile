# Worker image: Python packages plus the compiled solver binaries; joins a Ray head.
FROM python:3.11-slim
RUN apt-get update && apt-get install -y --no-install-recommends g++ make cmake && rm -rf /var/lib/apt/lists/*
WORKDIR /opt/qdmapper
COPY pyproject.toml README.md ./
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
ENV RAY_AUTH_MODE=disabled QDMAPPER_SOLVER_DIR=/opt/qdmapper/solvers/build/bin
# Same steps as `make solvers` in the Makefile; keep the two in step.
CMD ["sh", "-c", "ray start --address=${RAY_HEAD:-head:6379} --num-cpus=${NUM_CPUS:-2} --block"]
