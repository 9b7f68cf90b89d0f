# A Ray head running the coordinator plus N workers: `docker compose -f docker/compose.yaml up --scale worker=4`.
# Every node reads the cluster's Ray token from the secret file docker/ray_token (make it
# once with `(umask 077; ray get-auth-token --generate > docker/ray_token)`; never commit it). The
# coordinator's HTTP port is published on the host's loopback only; Ray's ports (6379-6385,
# 10002-10199, fixed in the images) stay on the compose network: publish none of them.
services:
  head:
    build: {context: .., dockerfile: docker/coordinator.Dockerfile}
    ports: ["127.0.0.1:8000:8000"]
    volumes: ["qdmapper-data:/data"]
    environment: {NUM_CPUS: "2"}
    secrets: [ray_token]
    shm_size: 1gb
  worker:
    build: {context: .., dockerfile: docker/worker.Dockerfile}
    depends_on: [head]
    environment: {RAY_HEAD: "head:6379", NUM_CPUS: "2"}
    secrets: [ray_token]
    shm_size: 1gb
secrets:
  ray_token: {file: ./ray_token}
volumes:
  qdmapper-data: {}
