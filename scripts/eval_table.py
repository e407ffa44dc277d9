#!/usr/bin/env python3
"""The results table of issue 16: every committed policy on every evaluation
suite, run by a pmtg-server, with the reports' digests.

    cargo build --release -p pmtg-server -p pmtg-ars
    .venv-train/bin/python scripts/eval_table.py            # PPO rows need stable-baselines3
    .venv/bin/python scripts/eval_table.py --no-ppo          # without torch

Policies: every ARS policy file under docs/results (linear and MLP), the PPO
models under docs/results/ppo-models (each `NAME.zip` with `NAME.json` saying
its env and controller) and under docs/results/ppo-minitaur (each run folder's
`model.zip`, the best evaluation, and `final-model.zip`, with their
`vecnormalize.pkl` / `final-vecnormalize.pkl` observation statistics and the
run's `summary.json`), the zero policy and a seeded random one. A policy
runs on every suite of its env whose observation and action shapes it fits
(the Minitaur's vanilla policies fit none of the PMTG suites: "n/a").

ARS, zero and random run through `pmtg-ars eval --suite ... --target` (the
server runs the suite, pmtg-ars acts); PPO through
`pmtg_client.evaluate_model`. Writes every report, byte for byte, to
docs/results/eval/reports.jsonl (one per line; `pmtg-ars verify-report`
checks one saved alone), the table to docs/results/eval/README.md, and the
same table into README.md between its `eval-table` markers.
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "client-py" / "src"))

import pmtg_client  # noqa: E402
from pmtg_client import Connection, LocalServer, verify_report  # noqa: E402

OUT = ROOT / "docs" / "results" / "eval"
BEGIN, END = "<!-- eval-table:begin -->", "<!-- eval-table:end -->"


def say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def ars_policies() -> list[pathlib.Path]:
    out = []
    for p in sorted((ROOT / "docs" / "results").rglob("*.json")):
        if "eval" in p.relative_to(ROOT / "docs" / "results").parts[:1]:
            continue
        try:
            d = json.loads(p.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            continue
        if isinstance(d, dict) and "env" in d and ("weights" in d or "layers" in d) and "obs_mean" in d:
            out.append(p)
    return out


def fits(policy: pathlib.Path, env: str, controller: str) -> bool:
    d = json.loads(policy.read_text())
    return d["env"] == env and d["config"].get("controller", "pmtg") == controller


def run_ars(ars: str, target: str, suite: str, policy: str) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / "r.json"
        r = subprocess.run([ars, "eval", "--suite", suite, "--policy", policy, "--target", target, "--report", str(out)],
                           capture_output=True, text=True, cwd=ROOT)
        if r.returncode != 0:
            raise RuntimeError(f"pmtg-ars eval --suite {suite} --policy {policy}: {r.stderr.strip().splitlines()[-1]}")
        return out.read_text()


class NormalizedModel:
    """A PPO model whose observations go through frozen VecNormalize
    statistics first (the training run's), as the model saw them."""

    def __init__(self, model, vecnorm_pkl: pathlib.Path):
        import pickle

        with open(vecnorm_pkl, "rb") as f:
            self.vecnorm = pickle.load(f)  # what VecNormalize.load reads, without an env
        self.model = model

    def predict(self, obs, deterministic: bool = True):
        obs = self.vecnorm.normalize_obs(obs) if self.vecnorm.norm_obs else obs
        return self.model.predict(obs, deterministic=deterministic)


def ppo_models() -> list[tuple[str, dict, pathlib.Path]]:
    """(row label, {"env", "controller"}, model zip) of every committed PPO model."""
    out = []
    results = ROOT / "docs" / "results"
    for meta in sorted((results / "ppo-models").glob("*.json")):
        out.append((f"ppo-models/{meta.stem}.zip", json.loads(meta.read_text()), meta.with_suffix(".zip")))
    for summary in sorted((results / "ppo-minitaur").glob("*/summary.json")):
        m = json.loads(summary.read_text())
        for name in ("model.zip", "final-model.zip"):
            if (summary.parent / name).is_file():
                out.append((str((summary.parent / name).relative_to(results)), m, summary.parent / name))
    return out


def run_ppo(target: str, suite: str, model_zip: pathlib.Path) -> str:
    from stable_baselines3 import PPO

    model = PPO.load(model_zip, device="cpu")
    # A run folder's model.zip / final-model.zip has its statistics beside it.
    stats = model_zip.with_name(model_zip.name.removesuffix("model.zip") + "vecnormalize.pkl")
    if model_zip.name.endswith("model.zip") and stats.is_file():
        model = NormalizedModel(model, stats)
    return pmtg_client.evaluate_model(model, suite, target=target, client=f"eval_table.py, PPO {model_zip.name}").text


def cell(report: dict) -> str:
    s, digest = report["summary"], report["results_digest"].split(":")[1][:8]
    if "mean_speed_error" in s:
        ok = f", {s['successes']}/{s['episodes']} meet the bar" if "successes" in s else ""
        falls = f"{s['falls']} fall" + ("" if s["falls"] == 1 else "s")
        return f"{s['mean_speed_error']:.3f} m/s, {falls}{ok} (`{digest}`)"
    return f"{s['mean_target_distance']:.4f} (`{digest}`)"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--no-ppo", action="store_true", help="skip the PPO models (no stable-baselines3 needed)")
    ap.add_argument("--jobs", type=int, default=2, help="suites run at once (default 2: the machine's cores)")
    ap.add_argument("--ars", default=str(ROOT / "target" / "release" / "pmtg-ars"))
    ap.add_argument("--no-readme", action="store_true", help="do not rewrite README.md's table")
    ap.add_argument("--only", help="only suites whose id contains this (a quick check; implies --no-readme)")
    a = ap.parse_args()
    if not pathlib.Path(a.ars).is_file():
        say(f"{a.ars} is missing: cargo build --release -p pmtg-ars -p pmtg-server")
        return 1
    t0 = time.time()
    with LocalServer(binary=os.environ.get("PMTG_SERVER_BIN") or str(ROOT / "target" / "release" / "pmtg-server")) as srv:
        with Connection(srv.address) as c:
            suites = [s for s in c.list_suites() if not a.only or a.only in s.id]
            a.no_readme = a.no_readme or bool(a.only)
            server = c.server_info.server_version
        jobs: list[tuple[str, str, str, object]] = []  # (row label, suite id, kind, what)
        rows: dict[str, str] = {}  # label -> env
        na: set[tuple[str, str]] = set()
        for s in suites:
            controller = str(s.config.get("controller", "pmtg"))
            for p in ars_policies():
                label = str(p.relative_to(ROOT / "docs" / "results"))
                env = json.loads(p.read_text())["env"]
                if env != s.env_id:
                    continue
                rows[label] = env
                if fits(p, s.env_id, controller):
                    jobs.append((label, s.id, "ars", str(p.relative_to(ROOT))))
                else:
                    na.add((label, s.id))
            for name in ("zero", "random:0"):
                label = f"{s.env_id}: {name}"
                rows[label] = s.env_id
                jobs.append((label, s.id, "ars", name))
            for label, m, model_zip in ppo_models():
                if m["env"] != s.env_id:
                    continue
                rows[label] = m["env"]
                if a.no_ppo:
                    na.add((label, s.id))
                elif m["controller"] == controller:
                    jobs.append((label, s.id, "ppo", model_zip))
                else:
                    na.add((label, s.id))
        say(f"{len(jobs)} suite runs on pmtg-server {server} at {srv.address}, {a.jobs} at a time")
        results: dict[tuple[str, str], str] = {}

        def one(job):
            label, suite, kind, what = job
            text = run_ppo(srv.address, suite, what) if kind == "ppo" else run_ars(a.ars, srv.address, suite, what)
            assert verify_report(text), f"{label} on {suite}: the digest does not verify"
            return job, text

        with cf.ThreadPoolExecutor(a.jobs) as ex:
            futures = [ex.submit(one, j) for j in jobs]
            for n, fut in enumerate(cf.as_completed(futures), 1):
                if fut.exception() is not None:
                    # Fail now, not after every other job has run.
                    for f in futures:
                        f.cancel()
                job, text = fut.result()
                results[(job[0], job[1])] = text
                say(f"[{n}/{len(jobs)}, {time.time() - t0:.0f} s] {job[1]} {job[0]}: {cell(json.loads(text))}")
    OUT.mkdir(parents=True, exist_ok=True)
    with open(OUT / "reports.jsonl", "w") as f:
        for key in sorted(results):
            f.write(results[key] + "\n")
    lines = [f"Made by `scripts/eval_table.py` on pmtg-server {server} in {time.time() - t0:.0f} s: every committed "
             "policy on every suite of its env. Minitaur cells: mean speed error over the suite's 5 episodes, falls, "
             "episodes meeting the bar; figure-eight cells: mean distance to the target. In brackets, the first 8 "
             "hex digits of the report's `results_digest`; the reports are in `docs/results/eval/reports.jsonl`. "
             "n/a: the policy does not fit the suite (another controller).", ""]
    for env in sorted({e for e in rows.values()}):
        cols = [s for s in suites if s.env_id == env]
        lines.append("| policy | " + " | ".join(f"`{s.id}`" for s in cols) + " |")
        lines.append("|---" * (len(cols) + 1) + "|")
        for label in sorted((r for r, e in rows.items() if e == env), key=lambda r: (not r.startswith(env), r)):
            cells = []
            for s in cols:
                t = results.get((label, s.id))
                cells.append(cell(json.loads(t)) if t else "n/a")
            lines.append(f"| `{label}` | " + " | ".join(cells) + " |")
        lines.append("")
    table = "\n".join(lines)
    (OUT / "README.md").write_text("# Every committed policy on every evaluation suite\n\n" + table)
    if not a.no_readme:
        readme = (ROOT / "README.md").read_text()
        if BEGIN in readme and END in readme:
            head, rest = readme.split(BEGIN, 1)
            _, tail = rest.split(END, 1)
            (ROOT / "README.md").write_text(f"{head}{BEGIN}\n{table}\n{END}{tail}")
        else:
            say(f"README.md has no {BEGIN} ... {END} markers: table written to {OUT / 'README.md'} only")
    say(f"wrote {OUT / 'reports.jsonl'} ({len(results)} reports) and {OUT / 'README.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
