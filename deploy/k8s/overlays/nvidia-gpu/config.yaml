---
apiVersion: v1
kind: ConfigMap
metadata:
  name: voxelizer-config
data:
  VOXELIZER_BACKEND: "auto"
  VOXELIZER_EGL_DEVICE: "hardware"
  VOXELIZER_WORKERS: "4"
