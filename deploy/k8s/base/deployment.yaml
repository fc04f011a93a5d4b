---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: voxelizer
spec:
  replicas: 2
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  template:
    metadata:
      # Prometheus scrapes the server's /metrics (VOXELIZER_METRICS_LISTEN).
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9090"
        prometheus.io/path: /metrics
    spec:
      # Above the server's drain timeout (drain-timeout-ms in server.toml, 30 s): SIGTERM stops
      # new calls (health NOT_SERVING, so the readiness probe takes the pod out of the Services)
      # and gives in-flight jobs that long before they are cancelled; the kubelet must not
      # SIGKILL sooner.
      terminationGracePeriodSeconds: 45
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: voxelizer
          image: voxelizer
          # Settings: server.toml (from ConfigMap voxelizer-server-config, mounted below), then
          # the environment from ConfigMap voxelizer-config over it.
          args: ["--config", "/etc/voxelizer/config/server.toml"]
          envFrom:
            - configMapRef:
                name: voxelizer-config
          volumeMounts:
            - name: server-config
              mountPath: /etc/voxelizer/config
              readOnly: true
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9090
              protocol: TCP
          # grpc.health.v1: SERVING once the workers' contexts are up, NOT_SERVING while draining.
          readinessProbe:
            grpc:
              port: 50051
            initialDelaySeconds: 2
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50051
            initialDelaySeconds: 10
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          resources:
            requests:
              cpu: "2"
              memory: 4Gi
            limits:
              memory: 8Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
      volumes:
        - name: server-config
          configMap:
            name: voxelizer-server-config
