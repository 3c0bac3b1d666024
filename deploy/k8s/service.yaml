apiVersion: v1
kind: Service
metadata:
  name: uav-route
  namespace: uav-route
  labels:
    app.kubernetes.io/name: uav-route
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: uav-route
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
---
# Headless: one DNS A record per ready pod, for Prometheus dns_sd_configs (deploy/prometheus).
apiVersion: v1
kind: Service
metadata:
  name: uav-route-pods
  namespace: uav-route
  labels:
    app.kubernetes.io/name: uav-route
    app.kubernetes.io/component: metrics
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector:
    app.kubernetes.io/name: uav-route
  ports:
    - name: http
      port: 8000
      targetPort: http
      protocol: TCP
