---
# The voxelizer service: a Deployment of voxelizer-server replicas behind a ClusterIP Service,
# plus a headless Service for client-side round-robin (voxelize --server
# dns:///voxelizer-headless:50051). Use an overlay: overlays/cpu or overlays/nvidia-gpu.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
# commonLabels and patchesStrategicMerge (not labels/patches): Debian's kubectl 1.20 embeds
# kustomize 2.0, which knows only these.
commonLabels:
  app.kubernetes.io/name: voxelizer
resources:
  - configmap.yaml
  - deployment.yaml
  - service.yaml
  - service-headless.yaml
  - pdb.yaml
  - hpa.yaml
# The server's config file, mounted by deployment.yaml. A generated ConfigMap's name ends in a
# hash of the file, so a changed file rolls the pods (the server reads it only at start).
configMapGenerator:
  - name: voxelizer-server-config
    files:
      - server.toml
images:
  - name: voxelizer
    newName: voxelizer
    newTag: latest
