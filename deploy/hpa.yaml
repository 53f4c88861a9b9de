# More replicas of the service when its validation processes are busy: they are CPU
# bound (one core each), so CPU utilisation against the request (2 cores) says it.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: pkmcheck
  labels:
    app.kubernetes.io/name: pkmcheck
    app.kubernetes.io/component: service
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: pkmcheck
  minReplicas: 1
  maxReplicas: 4
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    # a validation lasts seconds, a pod takes about as long to be ready: scale down
    # slowly so that a burst does not make replicas come and go
    scaleDown:
      stabilizationWindowSeconds: 300
