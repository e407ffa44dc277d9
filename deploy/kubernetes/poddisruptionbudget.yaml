# Voluntary disruptions (node drains, upgrades) take at most one replica at a
# time; trainers re-run that replica's rollouts on the others.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: pmtg
  labels:
    app.kubernetes.io/name: pmtg
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: pmtg
