---
# GPU nodes: one NVIDIA GPU per pod (gpu.yaml) and 4 workers on it (--egl-device all, config.yaml);
# the NVIDIA container runtime injects its EGL driver (the image sets
# NVIDIA_DRIVER_CAPABILITIES=compute,graphics,utility).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
# bases (not resources): kustomize 2.0 in Debian's kubectl takes directories only there.
bases:
  - ../../base
patchesStrategicMerge:
  - config.yaml
  - gpu.yaml
