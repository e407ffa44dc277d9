"""Config helpers shared by every trainer: command-line `KEY=VALUE` pairs, and
the Minitaur's domain-randomisation spec in the syntax `pmtg-ars train
--randomize` takes."""
from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any


def config_pairs(pairs: Iterable[str], flag: str = "--config") -> dict[str, Any]:
    """Command-line `KEY=VALUE` pairs as env config (later pairs win): `true`
    and `false` as bools, else an int, else a float, else the string. Only the
    syntax is checked here (`ValueError` naming `flag` and the pair); the server
    checks the keys and their bounds when the env is made."""
    cfg: dict[str, Any] = {}
    for p in pairs:
        if "=" not in p:
            raise ValueError(f"{flag} {p!r}: expected KEY=VALUE")
        k, v = p.split("=", 1)
        val: Any = v
        if v in ("true", "false"):
            val = v == "true"
        else:
            for conv in (int, float):
                try:
                    val = conv(v)
                    break
                except ValueError:
                    pass
        cfg[k.strip()] = val
    return cfg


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
