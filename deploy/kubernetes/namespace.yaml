apiVersion: v1
kind: Namespace
metadata:
  name: pmtg
  labels:
    app.kubernetes.io/part-of: pmtg
