---
# One host: docker compose -f deploy/compose.yaml up --build (or podman-compose).
services:
  voxelizer:
    build:
      context: ..
      dockerfile: Dockerfile
    image: voxelizer:latest
    ports:
      - "50051:50051"
    environment:
      VOXELIZER_LISTEN: "0.0.0.0:50051"
      VOXELIZER_WORKERS: "2"
      VOXELIZER_BACKEND: "auto"
      VOXELIZER_DRAIN_TIMEOUT_MS: "30000"
      VOXELIZER_LOG_FORMAT: "json"
    # Above the drain timeout, as in Kubernetes.
    stop_grace_period: 45s
    restart: unless-stopped
