---
# One virtual IP for clients that use one connection per call or an L7 proxy.
apiVersion: v1
kind: Service
metadata:
  name: voxelizer
spec:
  type: ClusterIP
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: grpc
