---
# One NVIDIA GPU per pod; config.yaml's 4 workers share it (one context each). Raise the count
# here and VOXELIZER_WORKERS with it (a multiple) to spread a pod over several GPUs.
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
