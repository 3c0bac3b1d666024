# Example only: create the real secret out of band, e.g.
#   kubectl -n uav-route create secret generic uav-route-api-key --from-literal=api-key="$(openssl rand -hex 32)"
# Clients then send `Authorization: Bearer <key>`. To run without a key, remove
# UAV_ROUTE_API_KEY_FILE and the api-key volume from deployment.yaml.
apiVersion: v1
kind: Secret
metadata:
  name: uav-route-api-key
  namespace: uav-route
type: Opaque
stringData:
  api-key: replace-me-with-a-long-random-token
