# Strategic-merge patch: TLS flags and the pmtg-tls Secret (type kubernetes.io/tls).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: pmtg
  namespace: pmtg
spec:
  template:
    spec:
      containers:
        - name: pmtg-server
          args:
            - --listen=0.0.0.0:50051
            - --health-listen=0.0.0.0:8081
            - --auth-token-file=/run/secrets/pmtg/token
            - --tls-cert=/run/secrets/pmtg-tls/tls.crt
            - --tls-key=/run/secrets/pmtg-tls/tls.key
            - --shutdown-grace=10
            - --max-sessions=256
          volumeMounts:
            - name: tls
              mountPath: /run/secrets/pmtg-tls
              readOnly: true
      volumes:
        - name: tls
          secret:
            secretName: pmtg-tls
            defaultMode: 0440
