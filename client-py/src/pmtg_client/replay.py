"""A Minitaur episode as one self-contained HTML file you open in a browser:
the robot in 3D (three.js, inlined, no network), play/pause, scrubbing, speed,
and the speed-profile and TG-parameter plots under it with a cursor that
follows the time. The same page as `pmtg-ars eval --html`.

    env = pmtg_client.make("minitaur", target=..., info_body_poses=True)
    keys, rows = pmtg_client.replay.record(env, policy_fn, seed=0)
    pmtg_client.replay.write_html("walk.html", keys, rows, dt=env.pmtg_spec.control_dt)

or from a `trace.csv` that `pmtg-ars eval` wrote (`python -m pmtg_client.replay trace.csv out.html`).
The info rows must carry the body poses: make the env with `info_body_poses=True`.
"""
from __future__ import annotations

import argparse
import base64
import csv
import html
import json
import re
from collections.abc import Callable, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

_NEEDED = ("pose_chassis_px", "foot_0_x", "push_x")


def _asset(name: str) -> str:
    return resources.files("pmtg_client").joinpath("_replay", name).read_text(encoding="utf-8")


def page(keys: Sequence[str], rows: np.ndarray, dt: float, title: str = "pmtg replay", every: int = 2) -> str:
    """The HTML of the replay: `rows` is float [steps, len(keys)] (one info row
    per control step `dt` seconds apart), drawn every `every`-th row."""
    keys = list(keys)
    missing = [k for k in _NEEDED if k not in keys]
    if missing:
        raise ValueError(f"the trace has no {missing}: record it from an env made with info_body_poses=True")
    table = np.ascontiguousarray(np.asarray(rows, dtype="<f4")[:: max(1, every)])
    if table.ndim != 2 or table.shape[1] != len(keys) or table.shape[0] == 0:
        raise ValueError(f"rows: shape {np.shape(rows)}, expected (steps >= 1, {len(keys)})")
    data = json.dumps({"keys": keys, "dt": dt * max(1, every), "rows_b64": base64.b64encode(table.tobytes()).decode()})
    parts = {"TITLE": html.escape(title), "DATA": data, "THREE": _asset("three.module.min.js"),
             "THREE_LICENSE": _asset("three-LICENSE")}
    return re.sub(r"__(TITLE|DATA|THREE_LICENSE|THREE)__", lambda m: parts[m.group(1)], _asset("replay.html"))


def write_html(path: str | Path, keys: Sequence[str], rows: np.ndarray, dt: float, title: str = "pmtg replay",
               every: int = 2) -> Path:
    """Writes `page(...)` to `path` and returns it."""
    path = Path(path)
    path.write_text(page(keys, rows, dt, title, every), encoding="utf-8")
    return path


def read_trace_csv(path: str | Path) -> tuple[list[str], np.ndarray]:
    """The info keys and rows of a `trace.csv` from `pmtg-ars eval`."""
    with open(path, newline="") as f:
        r = csv.reader(f)
        header = next(r)
        rows = np.array([[float(x) for x in row[1:]] for row in r], dtype=np.float32)
    return header[1:], rows


def record(env: Any, policy: Callable[[np.ndarray], np.ndarray], seed: int | None = None) -> tuple[list[str], np.ndarray]:
    """Runs one episode of `env` (a `pmtg_client.make` env) under `policy(obs) ->
    action` and returns its info keys and rows."""
    keys = list(env.pmtg_spec.info_keys)
    obs, info = env.reset(seed=seed)
    rows, done = [], False
    while not done:
        obs, _, term, trunc, info = env.step(policy(obs))
        rows.append([info[k] for k in keys])
        done = term or trunc
    return keys, np.array(rows, dtype=np.float32)


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m pmtg_client.replay", description=__doc__.split("\n\n")[0])
    ap.add_argument("trace", help="trace.csv from pmtg-ars eval (a Minitaur episode)")
    ap.add_argument("out", help="the HTML file to write")
    ap.add_argument("--dt", type=float, default=0.01, help="seconds per trace row (default 0.01)")
    ap.add_argument("--title", default=None)
    a = ap.parse_args(argv)
    keys, rows = read_trace_csv(a.trace)
    out = write_html(a.out, keys, rows, a.dt, a.title or f"pmtg replay: {a.trace}")
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB, {len(rows)} steps)")


if __name__ == "__main__":
    main()
