---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: voxelizer
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: voxelizer
