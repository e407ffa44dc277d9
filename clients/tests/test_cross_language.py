"""The example clients in TypeScript (Node) and C++ against a real server
(issue 16): each builds, runs a suite with the shared example policies, and
gets the report the Python client and pmtg-ars get for the same actions
(equal `results_digest`, equal episodes and summary).

Run from the repository root after `bash clients/build.sh`:
    .venv/bin/python -m pytest -q clients/tests
"""
from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess

import pytest

import pmtg_client
from pmtg_client import Connection, LocalServer, evaluate, example_policy, verify_report

ROOT = pathlib.Path(__file__).resolve().parents[2]
TS = ROOT / "clients" / "typescript" / "dist" / "evaluate.js"
CPP = ROOT / "clients" / "cpp" / "build" / "pmtg-evaluate"
CASES = [("figure-eight-pmtg-v1", "fixed"), ("figure-eight-reactive-v1", "zero"),
         ("figure-eight-reactive-time-v1", "fixed")]


def _ars() -> str | None:
    for p in (os.environ.get("PMTG_ARS_BIN"), ROOT / "target" / "release" / "pmtg-ars",
              ROOT / "target" / "debug" / "pmtg-ars"):
        if p and pathlib.Path(p).is_file():
            return str(p)
    return shutil.which("pmtg-ars")


@pytest.fixture(scope="module")
def target():
    with LocalServer() as s:
        yield s.address


def _run(cmd: list[str], out: pathlib.Path) -> dict:
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"{cmd[0]} failed ({r.returncode}):\n{r.stderr}"
    text = out.read_text()
    assert verify_report(text), f"{cmd[0]}: the report's digest does not verify"
    return json.loads(text)


def _python(target: str, suite: str, policy: str) -> dict:
    with Connection(target) as c:
        info = {s.id: s for s in c.list_suites()}[suite]
        spec, _ = c.describe(info.env_id, **info.config)
        return evaluate(example_policy(policy, spec), suite, connection=c, client=f"python, policy {policy}").data


def _same_results(a: dict, b: dict, who: str) -> None:
    assert a["results_digest"] == b["results_digest"], f"{who}: results differ from Python's"
    assert a["episodes"] == b["episodes"] and a["summary"] == b["summary"] and a["suite"] == b["suite"], who


@pytest.mark.parametrize("suite,policy", CASES)
def test_typescript_gives_the_python_report(target, tmp_path, suite, policy):
    if not TS.is_file():
        pytest.fail(f"{TS} is not built: run `bash clients/build.sh` first")
    node = shutil.which("node")
    assert node, "node is not installed"
    got = _run([node, str(TS), "--target", target, "--suite", suite, "--policy", policy, "--out",
                str(tmp_path / "ts.json")], tmp_path / "ts.json")
    assert got["client"].startswith("pmtg-client-ts (Node")
    _same_results(got, _python(target, suite, policy), "typescript")


@pytest.mark.parametrize("suite,policy", CASES)
def test_cpp_gives_the_python_report(target, tmp_path, suite, policy):
    if not CPP.is_file():
        pytest.fail(f"{CPP} is not built: run `bash clients/build.sh` first")
    got = _run([str(CPP), "--target", target, "--suite", suite, "--policy", policy, "--out",
                str(tmp_path / "cpp.json")], tmp_path / "cpp.json")
    assert got["client"].startswith("pmtg-evaluate (C++")
    _same_results(got, _python(target, suite, policy), "c++")


def test_rust_pmtg_ars_zero_gives_the_python_report(target, tmp_path):
    ars = _ars()
    if ars is None:
        pytest.fail("pmtg-ars is not built (cargo build -p pmtg-ars)")
    suite = "figure-eight-reactive-v1"
    got = _run([ars, "eval", "--suite", suite, "--policy", "zero", "--target", target, "--report",
                str(tmp_path / "ars.json")], tmp_path / "ars.json")
    _same_results(got, _python(target, suite, "zero"), "pmtg-ars")


def test_the_example_clients_report_a_bad_suite_precisely(target):
    node = shutil.which("node")
    for cmd in ([node, str(TS)], [str(CPP)]):
        r = subprocess.run([*cmd, "--target", target, "--suite", "nope-v1"], capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 1
        assert "unknown evaluation suite" in r.stderr and "minitaur-walk-v1" in r.stderr, r.stderr
        assert "NOT_FOUND" in r.stderr or "status 5" in r.stderr, r.stderr


def test_policies_agree_with_the_client_library():
    assert pmtg_client.example_policy is example_policy
