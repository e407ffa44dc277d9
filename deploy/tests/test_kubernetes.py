"""deploy/kubernetes against the Kubernetes API schemas (kubernetes-validate,
pinned in deploy/tests/requirements.txt, strict: unknown fields are errors)
and against what the server needs: probes on its health listener, the
grace periods matched, selectors that select the pods, Secrets mounted where
the flags read them."""

from __future__ import annotations

import kubernetes_validate
import pytest

from manifests import KUBE, container, flags, load, resources, tls_deployment

# The oldest Kubernetes with GA native gRPC probes and the newest the
# validator knows.
VERSIONS = ["1.27", kubernetes_validate.latest_version()]


def every_object():
    files = sorted(p for p in KUBE.rglob("*.yaml") if p.name != "kustomization.yaml" and p.parent == KUBE)
    assert {p.name for p in files} >= {"deployment.yaml", "service.yaml", "poddisruptionbudget.yaml"}
    out = [(p.name, d) for p in files for d in load(p)]
    out.append(("tls/ (patched deployment)", tls_deployment()))
    return out


@pytest.mark.parametrize("version", VERSIONS)
def test_every_manifest_validates_against_the_api_schema(version):
    for name, obj in every_object():
        try:
            kubernetes_validate.validate(obj, version, strict=True)
        except kubernetes_validate.ValidationError as e:
            pytest.fail(f"{name} ({obj['kind']}) is not a valid Kubernetes {version} object: {e.message} at {e.path}")


def test_the_validator_catches_a_wrong_field():
    """The validation is not vacuous: a misspelt field and a wrong type fail."""
    d = resources()["Deployment"]
    bad = {**d, "spec": {**d["spec"], "replica": 3}}
    with pytest.raises(kubernetes_validate.ValidationError):
        kubernetes_validate.validate(bad, VERSIONS[-1], strict=True)
    bad = {**d, "spec": {**d["spec"], "replicas": "three"}}
    with pytest.raises(kubernetes_validate.ValidationError):
        kubernetes_validate.validate(bad, VERSIONS[-1], strict=True)


def test_probes_grace_and_selectors_fit_the_server():
    r = resources()
    dep, svc, pdb = r["Deployment"], r["Service"], r["PodDisruptionBudget"]
    c, f = container(dep), flags(dep)
    health_port = int(f["--health-listen"].rsplit(":", 1)[1])
    grpc_port = int(f["--listen"].rsplit(":", 1)[1])
    for probe in ("readinessProbe", "livenessProbe"):
        assert c[probe]["grpc"]["port"] == health_port, probe
    assert c["readinessProbe"]["grpc"]["service"] == "pmtg.v1.EnvService"
    # The kubelet's SIGKILL comes after the server's own drain.
    grace = float(f["--shutdown-grace"])
    assert dep["spec"]["template"]["spec"]["terminationGracePeriodSeconds"] >= grace + 1
    pod_labels = dep["spec"]["template"]["metadata"]["labels"]
    for sel in (svc["spec"]["selector"], pdb["spec"]["selector"]["matchLabels"],
                dep["spec"]["selector"]["matchLabels"]):
        assert sel.items() <= pod_labels.items()
    assert svc["spec"]["clusterIP"] == "None", "the Service must be headless for dns:/// fan-out"
    assert svc["spec"]["ports"][0]["port"] == grpc_port
    ports = {p["name"]: p["containerPort"] for p in c["ports"]}
    assert ports == {"grpc": grpc_port, "health": health_port}
    # Memory requests and limits are set; the Secret is where the flag reads it.
    assert c["resources"]["requests"]["memory"] and c["resources"]["limits"]["memory"]
    mounts = {m["name"]: m["mountPath"] for m in c["volumeMounts"]}
    assert f["--auth-token-file"].startswith(mounts["token"] + "/")
    vols = {v["name"]: v["secret"]["secretName"] for v in dep["spec"]["template"]["spec"]["volumes"]}
    assert vols["token"] == "pmtg-token"
    assert dep["spec"]["template"]["spec"]["securityContext"]["runAsUser"] == 10001


def test_the_tls_overlay_mounts_what_its_flags_read():
    dep = tls_deployment()
    c, f = container(dep), flags(dep)
    mounts = {m["name"]: m["mountPath"] for m in c["volumeMounts"]}
    assert set(mounts) == {"token", "tls"}
    for flag in ("--tls-cert", "--tls-key"):
        assert f[flag].startswith(mounts["tls"] + "/"), flag
    assert f["--auth-token-file"].startswith(mounts["token"] + "/")
    assert flags(resources()["Deployment"]).items() <= f.items(), "the overlay keeps every base flag"
