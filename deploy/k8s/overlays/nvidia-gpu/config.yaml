---
# GPU nodes: --egl-device all spreads the workers round-robin over every NVIDIA EGL device the
# pod sees, one GL context per worker. The pod asks for one GPU (gpu.yaml), so its 4 workers all
# share that GPU. With nvidia.com/gpu: N, keep VOXELIZER_WORKERS a multiple of N (worker i runs
# on GPU i % N); tests/deploy/check_manifests.py checks that. Backend auto: where no GPU shows up
# (e.g. the runtime did not mount the driver) the workers run the CPU backend rather than llvmpipe.
apiVersion: v1
kind: ConfigMap
metadata:
  name: voxelizer-config
data:
  VOXELIZER_BACKEND: "auto"
  VOXELIZER_EGL_DEVICE: "all"
  VOXELIZER_WORKERS: "4"
