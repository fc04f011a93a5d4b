---
# voxelizer-server's flags, as the VOXELIZER_<FLAG> environment variables it reads
# (voxelizer-server --help lists them all). tests/deploy/check_manifests.py checks that every key
# names a real flag and that the ports and drain timeout agree with the Deployment.
apiVersion: v1
kind: ConfigMap
metadata:
  name: voxelizer-config
data:
  VOXELIZER_LISTEN: "0.0.0.0:50051"
  VOXELIZER_METRICS_LISTEN: "0.0.0.0:9090"
  VOXELIZER_WORKERS: "2"
  VOXELIZER_QUEUE_CAPACITY: "16"
  VOXELIZER_MEMORY_BUDGET_BYTES: "6G"
  VOXELIZER_MAX_UPLOAD_BYTES: "256M"
  VOXELIZER_DRAIN_TIMEOUT_MS: "30000"
  VOXELIZER_LOG_FORMAT: "json"
  VOXELIZER_LOG_LEVEL: "info"
