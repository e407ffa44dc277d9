"""Every committed policy, here (this project's env, `pmtg-ars eval`) and
there (the mirror on the reference), pushes on, on the same episode seeds:

    python -m pmtg_reference.transfer [--seeds 1000003,1,2] [--out table.md] [--json out.json]

The success bar (issue 4): no fall and mean |v - v_T| at most 0.08 m/s for
the slow walk (0.16 for the 0.8 m/s fast walk).

A policy trained with domain randomisation carries its ranges in its config
(`randomize_<key>`, and `<key>` at the range's centre). Those are for
training: both sides run it on the env's nominal values (the keys dropped,
so their defaults apply), unless `--as-trained` is given.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from . import mirror, ours


REPO = Path(__file__).resolve().parents[2]
BEGIN, END = "<!-- transfer-table:begin -->", "<!-- transfer-table:end -->"
SLOW_BAR = 0.08
"""The paper's success bar on the mean speed error (m/s) of the slow walk."""
FAST_BAR = 0.16
"""The bar of the 0.8 m/s fast walk."""
POLICIES = [
    # Session 12: session 11's PPO models (the best evaluations, exported with their
    # VecNormalize statistics by `python -m pmtg_train export-policy`), and the slow walk
    # trained under a random chassis shake (alone, and with session 6's randomisation).
    *[(f"slow walk, PMTG + PPO, seed {k}", f"docs/fidelity/session12/ppo-pmtg-seed{k}.json", 0.08) for k in range(3)],
    *[(f"slow walk, vanilla PPO, seed {k}", f"docs/fidelity/session12/ppo-reactive-seed{k}.json", 0.08)
      for k in range(3)],
    ("slow walk, PMTG, shake, seed 1", "docs/fidelity/session12/walk-shake-seed1.best-policy.json", 0.08),
    ("slow walk, PMTG, shake, seed 1, final", "docs/fidelity/session12/walk-shake-seed1.final-policy.json", 0.08),
    ("slow walk, PMTG, shake + randomised, seed 1",
     "docs/fidelity/session12/walk-shake-rand-seed1.best-policy.json", 0.08),
    ("slow walk, PMTG, shake + randomised, seed 1, final",
     "docs/fidelity/session12/walk-shake-rand-seed1.final-policy.json", 0.08),
    # Session 6: the two-layer MLP (mlp:64,64), the randomised and the amplitude-capped slow walks
    # on the 25 s walk TG, and the fast walk and bound from session 6's 25 s TGs.
    ("slow walk, PMTG, MLP 64x64, seed 1", "docs/results/minitaur-walk-pmtg-tg25-mlp-seed1.best-policy.json", 0.08),
    ("slow walk, PMTG, MLP 64x64, seed 2", "docs/results/minitaur-walk-pmtg-tg25-mlp-seed2.best-policy.json", 0.08),
    ("slow walk, PMTG, MLP 64x64, seed 3", "docs/results/minitaur-walk-pmtg-tg25-mlp-seed3.best-policy.json", 0.08),
    ("slow walk, PMTG, 25 s TG, randomised, seed 1",
     "docs/results/minitaur-walk-pmtg-tg25-rand-seed1.best-policy.json", 0.08),
    ("slow walk, PMTG, 25 s TG, randomised, seed 1, final",
     "docs/results/minitaur-walk-pmtg-tg25-rand-seed1.final-policy.json", 0.08),
    ("slow walk, PMTG, 25 s TG, amplitude cap 0.55, seed 1",
     "docs/results/minitaur-walk-pmtg-tg25-cap055-seed1.best-policy.json", 0.08),
    ("slow walk, PMTG, 25 s TG, amplitude cap 0.55, seed 1, final",
     "docs/results/minitaur-walk-pmtg-tg25-cap055-seed1.final-policy.json", 0.08),
    ("fast walk, PMTG, 25 s fast TG, seed 1", "docs/results/minitaur-fast-pmtg-tg25-seed1.best-policy.json", 0.16),
    ("bound, PMTG, 25 s bound TG, seed 1", "docs/results/minitaur-bound-pmtg-tg25-seed1.best-policy.json", 0.08),
    # Session 5's slow walk from the walk TG searched over 25 s episodes (best-evaluation
    # and final policies), and the same TG with residuals bounded at 0.1 rad.
    ("slow walk, PMTG, 25 s TG, seed 1", "docs/results/minitaur-walk-pmtg-tg25-seed1.best-policy.json", 0.08),
    ("slow walk, PMTG, 25 s TG, seed 2", "docs/results/minitaur-walk-pmtg-tg25-seed2.best-policy.json", 0.08),
    ("slow walk, PMTG, 25 s TG, seed 3", "docs/results/minitaur-walk-pmtg-tg25-seed3.best-policy.json", 0.08),
    ("slow walk, PMTG, 25 s TG, seed 1, final", "docs/results/minitaur-walk-pmtg-tg25-seed1.final-policy.json", 0.08),
    ("slow walk, PMTG, 25 s TG, seed 2, final", "docs/results/minitaur-walk-pmtg-tg25-seed2.final-policy.json", 0.08),
    ("slow walk, PMTG, 25 s TG, seed 3, final", "docs/results/minitaur-walk-pmtg-tg25-seed3.final-policy.json", 0.08),
    ("slow walk, PMTG, 25 s TG, residual 0.1, seed 1",
     "docs/results/minitaur-walk-pmtg-tg25-res01-seed1.best-policy.json", 0.08),
    ("slow walk, vanilla, seed 2", "docs/results/minitaur-walk-vanilla-seed2.best-policy.json", 0.08),
    ("slow walk, vanilla, seed 3", "docs/results/minitaur-walk-vanilla-seed3.best-policy.json", 0.08),
    # Session 4's runs (each the run's best-evaluation policy, docs/results/collect.sh).
    ("slow walk, PMTG, seed 1", "docs/results/minitaur-walk-pmtg-seed1.best-policy.json", 0.08),
    ("slow walk, PMTG, seed 2", "docs/results/minitaur-walk-pmtg-seed2.best-policy.json", 0.08),
    ("slow walk, PMTG, seed 3", "docs/results/minitaur-walk-pmtg-seed3.best-policy.json", 0.08),
    ("slow walk, PMTG, randomised, seed 1", "docs/results/minitaur-walk-pmtg-rand-seed1.best-policy.json", 0.08),
    ("slow walk, PMTG, randomised, seed 2", "docs/results/minitaur-walk-pmtg-rand-seed2.best-policy.json", 0.08),
    ("slow walk, PMTG, randomised, seed 3", "docs/results/minitaur-walk-pmtg-rand-seed3.best-policy.json", 0.08),
    ("slow walk, vanilla, seed 1", "docs/results/minitaur-walk-vanilla-seed1.best-policy.json", 0.08),
    ("fast walk, PMTG, seed 1", "docs/results/minitaur-fast-pmtg-seed1.best-policy.json", 0.16),
    # Not re-run in session 4: session 3's bound.
    ("bound, PMTG (session 3)", "docs/results/session3/minitaur-bound-pmtg.policy.json", 0.08),
]


def committed_policies() -> list[tuple[str, str, float]]:
    """Every Minitaur policy file under docs/results and docs/fidelity (the
    linear and MLP ARS policies and the exported PPO models), as (name, path,
    bar); the names are the repo-relative paths."""
    out = []
    for root in ("docs/results", "docs/fidelity"):
        for p in sorted((REPO / root).rglob("*.json")):
            rel = p.relative_to(REPO)
            if "eval" in rel.parts[2:3]:
                continue
            try:
                d = json.loads(p.read_text())
            except (json.JSONDecodeError, UnicodeDecodeError):
                continue
            if isinstance(d, dict) and d.get("env") == "minitaur" and ("weights" in d or "layers" in d):
                fast = float(d.get("config", {}).get("v_max", 0.4)) > 0.6
                out.append((str(rel), str(rel), FAST_BAR if fast else SLOW_BAR))
    return out


def _run(job):
    side, path, seed, config = job
    return here(Path(path), seed, config) if side == "here" else there(Path(path), seed)


def ars_binary() -> str:
    """The `pmtg-ars` binary (`$PMTG_ARS_BIN` overrides)."""
    return ours.built_binary("pmtg-ars", "PMTG_ARS_BIN")


def eval_summary(policy: Path, seed: int, config=()) -> dict:
    """`pmtg-ars eval`'s summary.json of one pushed episode here."""
    with tempfile.TemporaryDirectory() as d:
        cmd = [ars_binary(), "eval", "--policy", str(policy), "--seed", str(seed), "--pushes", "true",
               "--summary-only", "--out", d]
        for kv in config:
            cmd += ["--config", kv]
        subprocess.run(cmd, check=True, capture_output=True, text=True)
        return json.loads((Path(d) / "summary.json").read_text())


def here(policy: Path, seed: int, config=()) -> dict:
    s = eval_summary(policy, seed, config)
    return {"fell": s["fell"], "speed_error": s["mean_abs_speed_error"], "return": s["ret"], "steps": s["steps"]}


def there(policy: Path, seed: int) -> dict:
    return mirror.run_policy(str(policy), seed, pushes=True)


def nominal(policy: Path, out_dir: Path) -> Path:
    """`policy` with its randomisation dropped: every randomised key back to
    the env's default. The policy file itself when nothing is randomised."""
    p = json.loads(policy.read_text())
    c = p["config"]
    randomised = [k.removeprefix("randomize_") for k, v in c.items() if k.startswith("randomize_") and float(v) > 0.0]
    if not randomised:
        return policy
    for k in randomised:
        c.pop(k, None)
        c.pop(f"randomize_{k}", None)
    out = out_dir / f"nominal-{policy.parent.name}-{policy.name}"
    out.write_text(json.dumps(p))
    return out


def slow_walk_rows(files, out_dir: Path):
    """The slow-walk rows (bar 0.08) of committed transfer JSON files
    (repo-relative paths), and each row's policy with its randomisation
    dropped (`nominal`, written to `out_dir`), by path: what the session
    diagnostics that re-evaluate committed files start from."""
    rows = slow_walk_results(files)
    return rows, {r["path"]: nominal(REPO / r["path"], out_dir) for r in rows}


def slow_walk_results(files) -> list[dict]:
    """The slow-walk rows (bar 0.08) of committed transfer JSON files
    (repo-relative paths), as written: nothing is run or copied."""
    return [r for f in files for r in json.loads((REPO / f).read_text()) if r["bar"] <= SLOW_BAR]


def spearman(a, b) -> float:
    """Spearman's rank correlation of two sequences (ties ranked in order of
    appearance), what the session diagnostics compare here and there with."""
    import numpy as np

    def rank(x):
        order = np.argsort(np.asarray(x, dtype=float), kind="stable")
        r = np.empty(len(order))
        r[order] = np.arange(len(order))
        return r

    return float(np.corrcoef(rank(a), rank(b))[0, 1])


def meets(episode, bar: float = SLOW_BAR) -> bool:
    """The paper's success bar on one episode's summary (a dict with `fell`
    and `speed_error`, as `here`/`there` and the transfer JSON give it): no
    fall and a mean speed error at most `bar`."""
    return (not episode["fell"]) and episode["speed_error"] <= bar


def all_meet(episodes, bar: float = SLOW_BAR) -> bool:
    """Every episode meets the bar (what "transfers" means: 3 of 3 there)."""
    return all(meets(e, bar) for e in episodes)


def cell(rs, bar) -> str:
    errs = [r["speed_error"] for r in rs]
    falls = sum(r["fell"] for r in rs)
    met = sum(meets(r, bar) for r in rs)
    return f"{min(errs):.3f}-{max(errs):.3f} m/s, {falls} falls, {met}/{len(rs)} meet the bar"


def parse_policies(spec: str) -> list[tuple[str, str, float]]:
    """`--policies`: comma-separated `name=path` or bare `path` entries (a
    bare path is its own name), each with its bar: the fast walk's when
    "fast" is in the entry, else the slow walk's."""
    out = []
    for entry in spec.split(","):
        name, _, path = entry.strip().rpartition("=")
        if not path:
            raise SystemExit(f"--policies: entry {entry!r} has no path (expected name=path or path)")
        out.append((name or path, path, FAST_BAR if "fast" in entry else SLOW_BAR))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1000003,1,2")
    ap.add_argument("--policies", default=None,
                    help="name=path,... or path,... (repo-relative; a path alone is its own name) instead of the listed ones")
    ap.add_argument("--all", action="store_true",
                    help="every Minitaur policy file under docs/results and docs/fidelity instead of the listed ones")
    ap.add_argument("--jobs", type=int, default=1, help="episodes run at once (processes; default 1)")
    ap.add_argument("--config", action="append", default=[], help="KEY=VALUE for the 'here' side (e.g. a model option)")
    ap.add_argument("--as-trained", action="store_true",
                    help="keep a randomised policy's training ranges (default: its nominal values)")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--readme", action="store_true",
                    help=f"also write the table into README.md between its {BEGIN} ... {END} markers")
    a = ap.parse_args(argv)
    t0 = time.time()
    seeds = [int(s) for s in a.seeds.split(",")]
    policies = POLICIES
    if a.policies:
        policies = parse_policies(a.policies)
    elif a.all:
        policies = committed_policies()
    lines = ["| policy | here: speed error, falls | reference: speed error, falls |", "|---|---|---|"]
    out = []
    tmp = tempfile.TemporaryDirectory()
    todo = []
    for name, path, bar in policies:
        p = (REPO / path) if not Path(path).is_absolute() else Path(path)
        if not p.exists():
            print(f"skipped {name}: {path} does not exist", file=sys.stderr)
            continue
        if not a.as_trained:
            p = nominal(p, Path(tmp.name))
        todo.append((name, path, bar, p))
    jobs = [(side, str(p), s, tuple(a.config)) for (_, _, _, p) in todo for side in ("here", "there") for s in seeds]
    if a.jobs > 1:
        import concurrent.futures as cf

        with cf.ProcessPoolExecutor(a.jobs) as ex:
            results = list(ex.map(_run, jobs))
    else:
        results = [_run(j) for j in jobs]
    n = len(seeds)
    for i, (name, path, bar, _) in enumerate(todo):
        h, t = results[2 * n * i:2 * n * i + n], results[2 * n * i + n:2 * n * (i + 1)]
        out.append({"policy": name, "path": str(path), "bar": bar, "seeds": seeds, "here": h, "there": t})
        label = f"`{path}`" if name == path else f"{name} (`{path}`)"
        lines.append(f"| {label} | {cell(h, bar)} | {cell(t, bar)} |")
        print(lines[-1], file=sys.stderr, flush=True)
    table = "\n".join(lines)
    print(table)
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(f"Episode seeds {a.seeds}, pushes on; bar: no fall and mean |v - v_T| <= 0.08 m/s (0.16 fast).\n\n" + table + "\n")
    if a.json:
        a.json.write_text(json.dumps(out, indent=1))
    if a.readme:
        readme = REPO / "README.md"
        text = readme.read_text()
        if BEGIN not in text or END not in text:
            print(f"README.md has no {BEGIN} ... {END} markers", file=sys.stderr)
            return 1
        head, rest = text.split(BEGIN, 1)
        _, tail = rest.split(END, 1)
        note = (f"Made by `python -m pmtg_reference.transfer --readme` in {time.time() - t0:.0f} s: episode seeds "
                f"{a.seeds}, pushes on, each policy's randomisation dropped; bar: no fall and mean |v - v_T| <= "
                "0.08 m/s (0.16 for the fast walk). Each cell: the range of the episodes' speed errors, falls, "
                "episodes meeting the bar.")
        readme.write_text(f"{head}{BEGIN}\n{note}\n\n{table}\n{END}{tail}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
