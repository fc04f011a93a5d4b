---
# voxelize-load from the same image against every replica (the headless Service's addresses,
# round-robin), on the bundled mesh; the Job fails when more than 1% of the calls fail.
apiVersion: batch/v1
kind: Job
metadata:
  name: voxelizer-load-test
spec:
  backoffLimit: 0
  ttlSecondsAfterFinished: 3600
  template:
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
      containers:
        - name: load
          image: voxelizer
          command: ["voxelize-load"]
          args:
            - --target=dns:///voxelizer-headless:50051
            - --concurrency=16
            - --duration=2m
            - --resolution=128,256
            - --format=json
            - --max-error-rate=0.01
            - /usr/local/share/voxelizer/spot.obj
