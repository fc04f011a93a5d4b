---
# Voxelization is CPU- or GPU-bound per job; CPU utilisation tracks load on CPU nodes. On GPU
# nodes scale on a custom metric (queue depth, issue 7's metrics) if the adapter exists.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: voxelizer
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: voxelizer
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
