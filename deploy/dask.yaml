# A Dask cluster for `pkmcheck design --scheduler tcp://pkmcheck-dask-scheduler:8786`:
# a scheduler and its workers, from the same image as the service (it holds pkmcheck
# and distributed, so the tasks' functions import on the workers).
#
# Worker memory: one worker process per pod, one thread (the zone and fit computations
# hold the GIL), Dask's own limit 2048 MiB (it pauses and restarts a worker past it)
#   2048 MiB + 512 MiB headroom (the nanny process and Python's start) = 2560 MiB
apiVersion: apps/v1
kind: Deployment
metadata:
  name: pkmcheck-dask-scheduler
  labels:
    app.kubernetes.io/name: pkmcheck
    app.kubernetes.io/component: dask-scheduler
spec:
  replicas: 1  # a Dask cluster has one scheduler
  selector:
    matchLabels:
      app.kubernetes.io/name: pkmcheck
      app.kubernetes.io/component: dask-scheduler
  template:
    metadata:
      labels:
        app.kubernetes.io/name: pkmcheck
        app.kubernetes.io/component: dask-scheduler
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: scheduler
          image: pkmcheck:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["dask", "scheduler", "--port", "8786", "--dashboard-address", ":8787"]
          ports:
            - name: scheduler
              containerPort: 8786
            - name: http
              containerPort: 8787
          env:
            - name: HOME
              value: /tmp
          resources:
            requests:
              cpu: 500m
              memory: 1Gi
            limits:
              cpu: "1"
              memory: 1Gi
          # distributed's HTTP server answers /health "ok" (bokeh's dashboard pages are
          # not installed; the health route does not need them)
          readinessProbe:
            httpGet:
              path: /health
              port: http
            periodSeconds: 5
          livenessProbe:
            httpGet:
              path: /health
              port: http
            initialDelaySeconds: 15
            periodSeconds: 20
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir: {}
---
apiVersion: v1
kind: Service
metadata:
  name: pkmcheck-dask-scheduler
  labels:
    app.kubernetes.io/name: pkmcheck
    app.kubernetes.io/component: dask-scheduler
spec:
  selector:
    app.kubernetes.io/name: pkmcheck
    app.kubernetes.io/component: dask-scheduler
  ports:
    - name: scheduler
      port: 8786
      targetPort: scheduler
    - name: http
      port: 8787
      targetPort: http
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: pkmcheck-dask-worker
  labels:
    app.kubernetes.io/name: pkmcheck
    app.kubernetes.io/component: dask-worker
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: pkmcheck
      app.kubernetes.io/component: dask-worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: pkmcheck
        app.kubernetes.io/component: dask-worker
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: worker
          image: pkmcheck:0.1.0
          imagePullPolicy: IfNotPresent
          args:
            - dask
            - worker
            - tcp://pkmcheck-dask-scheduler:8786
            - --nworkers
            - "1"
            - --nthreads
            - "1"
            - --memory-limit
            - 2048MiB
            - --dashboard-address
            - :8788
            - --local-directory
            - /tmp/dask
          ports:
            - name: http
              containerPort: 8788
          env:
            - name: HOME
              value: /tmp
            - name: MPLCONFIGDIR
              value: /tmp/matplotlib
            # numpy's BLAS would start a thread per core of the node, not of the pod
            - name: OPENBLAS_NUM_THREADS
              value: "1"
          resources:
            requests:
              cpu: "1"
              memory: 2560Mi
            limits:
              cpu: "1"
              memory: 2560Mi
          readinessProbe:
            httpGet:
              path: /health
              port: http
            periodSeconds: 5
          livenessProbe:
            httpGet:
              path: /health
              port: http
            initialDelaySeconds: 20
            periodSeconds: 20
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir: {}
