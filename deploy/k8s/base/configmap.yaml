---
# voxelizer-server's settings that each pod reads from the environment, as VOXELIZER_<FLAG>
# (voxelizer-server --help lists them all): the ports, which the Deployment's ports and probes
# repeat, and what the overlays set per kind of node (backend, workers, CPU threads, EGL device).
# The rest is in the config file server.toml; a variable here overrides the file's key.
# tests/deploy/check_manifests.py checks that every key names a real flag and that the ports and
# the drain timeout the server ends up with agree with the Deployment.
apiVersion: v1
kind: ConfigMap
metadata:
  name: voxelizer-config
data:
  VOXELIZER_LISTEN: "0.0.0.0:50051"
  VOXELIZER_METRICS_LISTEN: "0.0.0.0:9090"
  VOXELIZER_WORKERS: "2"
