# For clusters with the Prometheus Operator (CRD monitoring.coreos.com/v1).
apiVersion: monitoring.coreos.com/v1
kind: ServiceMonitor
metadata:
  name: uav-route
  namespace: uav-route
  labels:
    app.kubernetes.io/name: uav-route
spec:
  selector:
    matchLabels:
      app.kubernetes.io/name: uav-route
      app.kubernetes.io/component: metrics  # the headless Service only: each pod once
  endpoints:
    - port: http
      path: /metrics
      interval: 15s
