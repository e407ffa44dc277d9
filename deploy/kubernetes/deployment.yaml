# pmtg-server replicas. Trainers find every ready replica through the headless
# Service's DNS name (service.yaml): pmtg-ars train --target
# dns:///pmtg.pmtg.svc.cluster.local:50051, which spreads rollouts over them
# and re-runs the rollouts of a replica that goes away.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: pmtg
  labels:
    app.kubernetes.io/name: pmtg
    app.kubernetes.io/component: server
spec:
  replicas: 3
  selector:
    matchLabels:
      app.kubernetes.io/name: pmtg
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 1
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: pmtg
        app.kubernetes.io/component: server
    spec:
      # The server drains for --shutdown-grace (10 s) after SIGTERM: in-flight
      # calls finish, new sessions are refused, readiness turns NOT_SERVING.
      # The kubelet's SIGKILL comes 5 s after that, time for the process to exit.
      terminationGracePeriodSeconds: 15
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: pmtg-server
          # Built from deploy/container/Dockerfile and pushed to your registry.
          image: pmtg-server:0.1.0
          imagePullPolicy: IfNotPresent
          args:
            - --listen=0.0.0.0:50051
            - --health-listen=0.0.0.0:8081
            - --auth-token-file=/run/secrets/pmtg/token
            - --shutdown-grace=10
            - --max-sessions=256
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: health
              containerPort: 8081
              protocol: TCP
          # Native gRPC probes (grpc.health.v1) on the plaintext health port;
          # readiness asks for the pmtg.v1 service, which turns NOT_SERVING
          # when the server starts draining, so the Service drops it first.
          readinessProbe:
            grpc:
              port: 8081
              service: pmtg.v1.EnvService
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 8081
            initialDelaySeconds: 5
            periodSeconds: 10
            failureThreshold: 3
          # Measured (deploy/bench/memory.py, docs/scaling.md): 8 MB idle, 0.35 MB per
          # Minitaur copy (32 one-copy sessions: 22 MB in all). A replica
          # serving ARS rollouts holds a few dozen copies at a time: 64 Mi
          # requested; the 512 Mi limit holds about 1,400 Minitaur copies.
          # Physics is CPU-bound: one core per replica, no CPU limit.
          resources:
            requests:
              cpu: "1"
              memory: 64Mi
            limits:
              memory: 512Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: token
              mountPath: /run/secrets/pmtg
              readOnly: true
      volumes:
        - name: token
          secret:
            # kubectl -n pmtg create secret generic pmtg-token --from-file=token=./token
            secretName: pmtg-token
            defaultMode: 0440
