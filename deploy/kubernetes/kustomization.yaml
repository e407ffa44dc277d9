# pmtg-server on Kubernetes: `kubectl apply -k deploy/kubernetes` (after
# creating the token Secret; see README.md here). With TLS: deploy/kubernetes/tls.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: pmtg
resources:
  - namespace.yaml
  - deployment.yaml
  - service.yaml
  - poddisruptionbudget.yaml
