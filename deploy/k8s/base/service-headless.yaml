---
# Every ready pod's address in DNS: gRPC clients balance over them themselves
# (voxelize --server dns:///voxelizer-headless:50051 uses round_robin), which a ClusterIP cannot
# do for long-lived HTTP/2 connections.
apiVersion: v1
kind: Service
metadata:
  name: voxelizer-headless
spec:
  clusterIP: None
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: grpc
