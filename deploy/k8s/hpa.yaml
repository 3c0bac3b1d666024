# Planning is CPU-bound: scale on CPU. Latency budgets hold while pods stay below ~70 % CPU.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: uav-route
  namespace: uav-route
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: uav-route
  minReplicas: 2
  maxReplicas: 20
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 30
      policies:
        - type: Percent
          value: 100
          periodSeconds: 30
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - type: Pods
          value: 1
          periodSeconds: 60
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: uav-route
  namespace: uav-route
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: uav-route
