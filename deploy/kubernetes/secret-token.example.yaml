# An example only (not in kustomization.yaml): prefer
#   kubectl -n pmtg create secret generic pmtg-token --from-file=token=./token
# with a token of 16+ visible ASCII characters, e.g. `openssl rand -hex 24 > token`.
apiVersion: v1
kind: Secret
metadata:
  name: pmtg-token
  namespace: pmtg
type: Opaque
stringData:
  token: REPLACE-WITH-A-RANDOM-TOKEN
