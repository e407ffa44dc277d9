"""deploy/kubernetes's manifests as Python objects: every file, the TLS
overlay applied as Kubernetes applies a strategic-merge patch (maps merged,
lists of named items merged by name, other lists replaced)."""

from __future__ import annotations

import pathlib

import yaml

KUBE = pathlib.Path(__file__).resolve().parents[1] / "kubernetes"


def load(path: pathlib.Path) -> list[dict]:
    return [d for d in yaml.safe_load_all(path.read_text()) if d is not None]


def resources() -> dict[str, dict]:
    """The base's resources by kind, as its kustomization lists them."""
    kustomization = load(KUBE / "kustomization.yaml")[0]
    out = {}
    for name in kustomization["resources"]:
        for d in load(KUBE / name):
            d.setdefault("metadata", {}).setdefault("namespace", kustomization.get("namespace"))
            out[d["kind"]] = d
    return out


def merge(base, patch):
    if isinstance(base, dict) and isinstance(patch, dict):
        out = dict(base)
        for k, v in patch.items():
            out[k] = merge(base[k], v) if k in base else v
        return out
    if (isinstance(base, list) and isinstance(patch, list) and base and patch
            and all(isinstance(x, dict) and "name" in x for x in base + patch)):
        out = [dict(x) for x in base]
        for p in patch:
            i = next((i for i, x in enumerate(out) if x["name"] == p["name"]), None)
            if i is None:
                out.append(p)
            else:
                out[i] = merge(out[i], p)
        return out
    return patch


def tls_deployment() -> dict:
    overlay = load(KUBE / "tls" / "kustomization.yaml")[0]
    (patch_file,) = [p["path"] for p in overlay["patches"]]
    (patch,) = load(KUBE / "tls" / patch_file)
    return merge(resources()["Deployment"], patch)


def container(deployment: dict) -> dict:
    (c,) = deployment["spec"]["template"]["spec"]["containers"]
    return c


def flags(deployment: dict) -> dict[str, str]:
    out = {}
    for a in container(deployment)["args"]:
        k, _, v = a.partition("=")
        out[k] = v
    return out
