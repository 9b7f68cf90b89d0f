# A Ray head running the coordinator plus N workers: `docker compose -f docker/compose.yaml up --scale worker=4`.
services:
  head:
    build: {context: .., dockerfile: docker/coordinator.Dockerfile}
    ports: ["8000:8000"]
    volumes: ["qdmapper-data:/data"]
    environment: {NUM_CPUS: "2"}
    shm_size: 1gb
  worker:
    build: {context: .., dockerfile: docker/worker.Dockerfile}
    depends_on: [head]
    environment: {RAY_HEAD: "head:6379", NUM_CPUS: "2"}
    shm_size: 1gb
volumes:
  qdmapper-data: {}
