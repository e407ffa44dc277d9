#!/usr/bin/env python3
"""Summarise pmtg-ars learning curves against the issue's success bar.

    python3 docs/results/summarize.py RUN_DIR [RUN_DIR ...]

Success bar (slow walk): an evaluation episode (fixed seed, pushes on) with no
fall and a mean absolute speed error of at most 0.2 * v_max (0.08 m/s at
v_max 0.4). Prints, per run: rollouts when the bar was first met, the best
evaluation, and the last one. Standard library only.
"""
import csv
import json
import pathlib
import sys


def summarize(run: pathlib.Path) -> dict:
    rows = list(csv.DictReader(open(run / "curve.csv")))
    state = json.load(open(run / "state.json"))
    v_max = state["config"].get("v_max", 0.4)
    bar = 0.2 * v_max
    ok = [r for r in rows if r["eval_fell"] == "0" and r["eval_speed_error"] and float(r["eval_speed_error"]) <= bar]
    best = max(rows, key=lambda r: float(r["eval_return"]))
    last = rows[-1]
    return {
        "run": run.name,
        "controller": state["config"].get("controller"),
        "seed": state["hyper"]["seed"],
        "rollouts": int(last["rollouts"]),
        "wall_s": float(last["wall_seconds"]),
        "first_success_rollouts": int(ok[0]["rollouts"]) if ok else None,
        "successful_evals": len(ok),
        "best_eval": (float(best["eval_return"]), float(best["eval_speed_error"] or "nan"), best["eval_fell"] == "1"),
        "last_eval": (float(last["eval_return"]), float(last["eval_speed_error"] or "nan"), last["eval_fell"] == "1"),
    }


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        s = summarize(pathlib.Path(arg))
        print(f"{s['run']}: {s['controller']} seed {s['seed']}: {s['rollouts']} rollouts in {s['wall_s']:.0f} s; "
              f"success bar first met at {s['first_success_rollouts']} rollouts ({s['successful_evals']} successful evals); "
              f"best eval return {s['best_eval'][0]:.1f} (speed error {s['best_eval'][1]:.3f}, fell {s['best_eval'][2]}); "
              f"last {s['last_eval'][0]:.1f} (speed error {s['last_eval'][1]:.3f}, fell {s['last_eval'][2]})")


def markdown_row(label: str, run: pathlib.Path) -> str:
    """One row of docs/results/README.md's ARS table."""
    s = summarize(run)
    first = f"**{s['first_success_rollouts']} rollouts**" if s["first_success_rollouts"] else f"not within {s['rollouts']}"
    b, l = s["best_eval"], s["last_eval"]
    return (f"| {label} | {first} | {s['successful_evals']} of {s['rollouts'] // 16} | {b[0]:.1f} ({b[1]:.3f} m/s) | "
            f"{l[0]:.1f} ({l[1]:.3f} m/s{', fell' if l[2] else ''}) | {s['wall_s']:.0f} s |")
