# Prometheus scrape config for uav-route (check: promtool check config deploy/prometheus/prometheus.yml).
global:
  scrape_interval: 15s
  evaluation_interval: 15s

rule_files:
  - rules.yml

scrape_configs:
  # A single instance, e.g. `uav-route serve` or `docker run -p 8000:8000 uav-route` on this host.
  - job_name: uav-route
    metrics_path: /metrics
    static_configs:
      - targets: ["127.0.0.1:8000"]

  # Kubernetes: every pod behind the headless Service uav-route-pods (deploy/k8s/service.yaml),
  # one worker per pod. (With the Prometheus Operator use deploy/k8s/servicemonitor.yaml instead.)
  - job_name: uav-route-k8s
    metrics_path: /metrics
    dns_sd_configs:
      - names: ["uav-route-pods.uav-route.svc.cluster.local"]
        type: A
        port: 8000
        refresh_interval: 30s
