---
apiVersion: v1
kind: ConfigMap
metadata:
  name: voxelizer-config
data:
  VOXELIZER_BACKEND: "cpu"
  VOXELIZER_WORKERS: "2"
  VOXELIZER_CPU_THREADS: "1"
