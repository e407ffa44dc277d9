# Headless: the name pmtg.pmtg.svc.cluster.local resolves to every ready
# replica's pod IP (no virtual IP, no connection-level balancing), which is
# what dns:/// targets in pmtg-ars and the Python client spread over.
apiVersion: v1
kind: Service
metadata:
  name: pmtg
  labels:
    app.kubernetes.io/name: pmtg
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: pmtg
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: grpc
