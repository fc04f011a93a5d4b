---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: voxelizer
spec:
  template:
    spec:
      tolerations:
        - key: nvidia.com/gpu
          operator: Exists
          effect: NoSchedule
      containers:
        - name: voxelizer
          resources:
            limits:
              nvidia.com/gpu: 1
