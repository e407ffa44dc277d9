# The same deployment serving TLS on the gRPC port (the health port stays
# plaintext for the kubelet's probes): kubectl apply -k deploy/kubernetes/tls
# after kubectl -n pmtg create secret tls pmtg-tls --cert=tls.crt --key=tls.key
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - ..
patches:
  - path: deployment-tls.yaml
