# One uvicorn worker per pod (UAV_ROUTE_WORKERS=1) with UAV_ROUTE_THREADS inference threads:
# keep threads <= the CPU limit, and scale with replicas (hpa.yaml), not workers.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: uav-route
  namespace: uav-route
  labels:
    app.kubernetes.io/name: uav-route
spec:
  replicas: 2
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: uav-route
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: uav-route
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8000"
        prometheus.io/path: /metrics
    spec:
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      terminationGracePeriodSeconds: 30
      containers:
        - name: uav-route
          image: uav-route:0.1.0
          imagePullPolicy: IfNotPresent
          ports:
            - name: http
              containerPort: 8000
              protocol: TCP
          env:
            - name: UAV_ROUTE_HOST
              value: "0.0.0.0"
            - name: UAV_ROUTE_PORT
              value: "8000"
            - name: UAV_ROUTE_WORKERS
              value: "1"
            - name: UAV_ROUTE_THREADS
              value: "2"
            - name: UAV_ROUTE_DEFAULT_BUDGET_MS
              value: "200"
            - name: UAV_ROUTE_MAX_POINTS
              value: "1000"
            - name: UAV_ROUTE_API_KEY_FILE
              value: /var/run/secrets/uav-route/api-key
          volumeMounts:
            - name: api-key
              mountPath: /var/run/secrets/uav-route
              readOnly: true
            - name: tmp
              mountPath: /tmp
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 1Gi
          startupProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 2
            failureThreshold: 60
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 2
            failureThreshold: 3
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
      volumes:
        - name: api-key
          secret:
            secretName: uav-route-api-key
            items:
              - key: api-key
                path: api-key
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi
