# Recording and alerting rules for uav-route (check: promtool check rules deploy/prometheus/rules.yml).
# Naming: level:metric:operations. The Grafana dashboard (deploy/grafana) reads these series.
groups:
  - name: uav-route-recording
    interval: 30s
    rules:
      - record: strategy:uav_route_request_duration_seconds:p50_5m
        expr: histogram_quantile(0.50, sum by (le, strategy) (rate(uav_route_request_duration_seconds_bucket{status="200"}[5m])))
      - record: strategy:uav_route_request_duration_seconds:p95_5m
        expr: histogram_quantile(0.95, sum by (le, strategy) (rate(uav_route_request_duration_seconds_bucket{status="200"}[5m])))
      - record: strategy:uav_route_request_duration_seconds:p99_5m
        expr: histogram_quantile(0.99, sum by (le, strategy) (rate(uav_route_request_duration_seconds_bucket{status="200"}[5m])))
      - record: :uav_route_request_duration_seconds:p99_5m
        expr: histogram_quantile(0.99, sum by (le) (rate(uav_route_request_duration_seconds_bucket{status="200"}[5m])))
      - record: status:uav_route_requests:rate5m
        expr: sum by (status) (rate(uav_route_request_duration_seconds_count[5m]))
      - record: :uav_route_requests:rate5m
        expr: sum(rate(uav_route_request_duration_seconds_count[5m]))
      - record: :uav_route_server_errors:ratio_rate5m
        expr: |
          (sum(rate(uav_route_request_duration_seconds_count{status=~"5.."}[5m])) or vector(0))
            / clamp_min(sum(rate(uav_route_request_duration_seconds_count[5m])), 1e-9)
      - record: reason:uav_route_rejected_requests:rate5m
        expr: sum by (reason) (rate(uav_route_rejected_requests_total[5m]))
      - record: :uav_route_budget_misses:ratio_rate5m
        expr: |
          sum(rate(uav_route_budget_misses_total[5m]))
            / clamp_min(sum(rate(uav_route_request_duration_seconds_count{status="200"}[5m])), 1e-9)
      - record: cause:uav_route_fallbacks:rate5m
        expr: sum by (cause) (rate(uav_route_fallbacks_total[5m]))
      - record: :uav_route_instance_points:p95_5m
        expr: histogram_quantile(0.95, sum by (le) (rate(uav_route_instance_points_bucket[5m])))

  - name: uav-route-alerts
    rules:
      - alert: UavRouteDown
        expr: up{job=~"uav-route.*"} == 0
        for: 2m
        labels:
          severity: critical
        annotations:
          summary: "uav-route target {{ $labels.instance }} is not scraped"
          description: "Prometheus has failed to scrape {{ $labels.instance }} for 2 minutes."
      - alert: UavRouteNotReady
        expr: min by (instance) (uav_route_ready) == 0
        for: 10m
        labels:
          severity: warning
        annotations:
          summary: "uav-route {{ $labels.instance }} serves the classical fallback only"
          description: "The learned model is not loaded (degraded mode); routes come from Clarke-Wright. See /readyz."
      - alert: UavRouteServerErrors
        expr: :uav_route_server_errors:ratio_rate5m > 0.01
        for: 5m
        labels:
          severity: critical
        annotations:
          summary: "uav-route 5xx ratio {{ $value | humanizePercentage }} over 5 minutes"
          description: "More than 1% of POST /route requests fail with a server error."
      - alert: UavRouteLatencyHigh
        expr: :uav_route_request_duration_seconds:p99_5m > 1
        for: 10m
        labels:
          severity: warning
        annotations:
          summary: "uav-route p99 latency {{ $value | humanizeDuration }}"
          description: "The 99th percentile of successful POST /route requests is above 1 s."
      - alert: UavRouteBudgetMisses
        expr: :uav_route_budget_misses:ratio_rate5m > 0.05
        for: 10m
        labels:
          severity: warning
        annotations:
          summary: "uav-route misses {{ $value | humanizePercentage }} of latency budgets"
          description: "More than 5% of routed requests took longer than their latency_budget_ms: add replicas or CPU."
      - alert: UavRoutePlannerFallbacks
        expr: sum(rate(uav_route_fallbacks_total{cause=~"infeasible_route|planner_error"}[15m])) > 0
        for: 15m
        labels:
          severity: warning
        annotations:
          summary: "uav-route's learned planner keeps failing or returning infeasible routes"
          description: "Answers fall back to Clarke-Wright (cause label); check the model and the server logs."
      - alert: UavRouteSaturated
        expr: sum by (instance) (uav_route_requests_in_flight) > 16
        for: 5m
        labels:
          severity: warning
        annotations:
          summary: "uav-route {{ $labels.instance }} has {{ $value }} requests in flight"
          description: "Requests queue for planning threads; latency budgets will be missed."
