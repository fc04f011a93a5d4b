---
# A Job that load-tests the deployed Service: kubectl apply -k deploy/k8s/load-test
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - job.yaml
images:
  - name: voxelizer
    newName: voxelizer
    newTag: latest
