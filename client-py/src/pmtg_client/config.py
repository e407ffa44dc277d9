"""Config helpers shared by every trainer: the Minitaur's domain-randomisation
spec in the syntax `pmtg-ars train --randomize` takes."""
from __future__ import annotations

import math


def randomize_config(spec: str) -> dict[str, float]:
    """`"friction=0.6:1.2,latency=0:0.02"` as config keys: each range becomes
    the key's value (its middle) and `randomize_<key>` (its half-width), so
    every episode draws the key from `[LOW, HIGH]` with its own seed. Only the
    syntax is checked here (`ValueError` naming the part); the server checks the
    keys and the ranges against their bounds when the env is made
    (`InvalidArgumentError` naming the key)."""
    cfg: dict[str, float] = {}
    for part in (p.strip() for p in spec.split(",")):
        if not part:
            continue
        key, eq, rng = part.partition("=")
        lo, sep, hi = rng.partition(":")
        try:
            low, high = float(lo), float(hi)
        except ValueError:
            low = high = math.nan
        if not key.strip() or not eq or not sep or not low <= high:
            raise ValueError(f"{part!r}: expected KEY=LOW:HIGH with numbers LOW <= HIGH")
        key = key.strip()
        cfg[key] = (low + high) / 2
        cfg[f"randomize_{key}"] = (high - low) / 2
    return cfg
