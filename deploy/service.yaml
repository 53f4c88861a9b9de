# The pkmcheck HTTP service: the image the repository's Dockerfile builds, one pod per
# replica, scaled by the HorizontalPodAutoscaler of hpa.yaml.
#
# Memory budget (the settings read by the service, PKMCHECK_* below): each validation
# process may use PKMCHECK_WORKER_MEMORY_MB of address space before it is replaced, and
# each of the PKMCHECK_WORKERS uvicorn workers runs PKMCHECK_MAX_CONCURRENT of them, so
#   1 worker × 2 processes × 2048 MiB + 512 MiB headroom = 4608 MiB
# where the headroom is the server process itself (the app, request bodies up to
# PKMCHECK_MAX_UPLOAD_BYTES = 64 MiB, answers being sent). Requests equal limits: the pod
# is never the first evicted, and a validation process that grows is stopped by its own
# limit (413) before the container's is reached. One core per validation process.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: pkmcheck
  labels:
    app.kubernetes.io/name: pkmcheck
    app.kubernetes.io/component: service
spec:
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: pkmcheck
      app.kubernetes.io/component: service
  template:
    metadata:
      labels:
        app.kubernetes.io/name: pkmcheck
        app.kubernetes.io/component: service
    spec:
      # PKMCHECK_SHUTDOWN_TIMEOUT_S (10 s) for the requests in progress, and the worker
      # processes' own stop, within the grace period
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001  # the image's user, pkmcheck
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: pkmcheck
          image: pkmcheck:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["pkmcheck", "serve", "--host", "0.0.0.0"]
          ports:
            - name: http
              containerPort: 8000
          env:
            - name: PKMCHECK_PORT
              value: "8000"
            - name: PKMCHECK_WORKERS
              value: "1"
            - name: PKMCHECK_MAX_CONCURRENT
              value: "2"
            - name: PKMCHECK_WORKER_MEMORY_MB
              value: "2048"
            - name: PKMCHECK_MAX_UPLOAD_BYTES
              value: "67108864"
          resources:
            requests:
              cpu: "2"
              memory: 4608Mi
            limits:
              cpu: "2"
              memory: 4608Mi
          # 200 once every validation process has started (503 while one is starting
          # or being replaced): traffic only then
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          # 503 only when no validation process is ready and the last starts all failed:
          # the pool cannot recover by itself, so the container is restarted
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            initialDelaySeconds: 20
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            # matplotlib's config and the answers' spool: the only writable place
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir:
            sizeLimit: 2Gi
---
apiVersion: v1
kind: Service
metadata:
  name: pkmcheck
  labels:
    app.kubernetes.io/name: pkmcheck
    app.kubernetes.io/component: service
spec:
  selector:
    app.kubernetes.io/name: pkmcheck
    app.kubernetes.io/component: service
  ports:
    - name: http
      port: 80
      targetPort: http
