# Session 33 diagnostic (docs/fidelity.md): the slow walk's open-loop speed against the TG parameters a policy moves, in
# both simulators. On the model a policy file was trained on (its randomisation dropped), the zero action (the nominal
# TG, no residual) is run here with the TG's nominal amplitude / frequency / height set to each case, 15 s, no pushes,
# and its commanded motor angles are replayed in the reference (as the suite's TG replay). Printed per case: the mean
# speed along world x over seconds 3-15 and the final heading, here and there, and their ratio.
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session33/gain.py [--policy FILE] [--jobs 2]
#       [--amplitudes 0.25,0.325,...] [--frequencies 2.3,2.69,3.1] [--heights -0.07] [--json OUT]
#       [--set KEY=VALUE ...]   (more overrides of this project's model, after the policy's)
#       [--reference-self-collision false]   (the reference's self-collision off, as session 3's toggles)
#       [--perturb 1,2,3]   (per case, one run per seed with seeded uniform random actions at 2% of the bounds added,
#                            `pmtg-fidelity trace --random-actions SEED --action-scale 0.02`: open-loop distances are
#                            chaotic, so a case is a spread, not one number; default: the zero action alone)
from __future__ import annotations

import concurrent.futures as cf
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from pmtg_reference import experiments as X
from pmtg_reference import ours, transfer

REPO = Path(__file__).resolve().parents[3]
SECONDS = 15.0
SKIP = 300  # control steps (3 s) before the speed is averaged
PERTURB_SCALE = 0.02


def opt(args, name, default):
    if name in args:
        i = args.index(name)
        v = args[i + 1]
        del args[i:i + 2]
        return v
    return default


def model_config(policy: str) -> dict:
    """The config a policy file was trained on, its randomisation dropped (as the transfer's "here")."""
    with tempfile.TemporaryDirectory() as d:
        config = json.loads(transfer.nominal(REPO / policy, Path(d)).read_text())["config"]
    return {k: v for k, v in config.items() if not k.startswith("randomize_")}


def tg_trace(config: dict, frequency: float, amplitude: float, height: float, perturb=None, overrides=None) -> dict:
    """This project's open-loop trace of the TG at one point (no pushes, SECONDS long): the zero action, or seeded
    random actions at PERTURB_SCALE of the bounds; `overrides` last."""
    c = dict(config)
    c.update({"pushes": False, "episode_seconds": SECONDS, "tg_nominal_amplitude": amplitude,
              "tg_nominal_frequency": frequency, "tg_nominal_height": height})
    c.update(overrides or {})
    if perturb is None:
        return ours.trace(config=c)
    return ours.trace(config=c, random_actions=perturb, action_scale=PERTURB_SCALE)


def case(job):
    config, amplitude, frequency, height, ref_self_collision, perturb = job
    t = tg_trace(config, frequency, amplitude, height, perturb)
    rows = t["rows"]
    here_x = np.array([r["distance"] for r in rows])
    ref = X.reference_replay([r["targets"] for r in rows], self_collision=ref_self_collision)
    there_x = np.array([r["distance"] for r in ref])
    dt = t["control_dt"]
    n = min(len(rows), len(ref))
    span = (n - 1 - SKIP) * dt
    return {"amplitude": amplitude, "frequency": frequency, "height": height, "perturb": perturb,
            "here_v": float((here_x[n - 1] - here_x[SKIP]) / span), "there_v": float((there_x[n - 1] - there_x[SKIP]) / span),
            "here_yaw": float(rows[n - 1]["yaw"]), "there_yaw": float(ref[n - 1]["yaw"]),
            "here_fell": bool(rows[-1]["fell"]), "there_fell": bool(ref[-1]["fell"])}


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    policy = opt(args, "--policy", "docs/fidelity/session29/walk-head-seed2.best-policy.json")
    jobs = int(opt(args, "--jobs", "2"))
    amps = [float(a) for a in opt(args, "--amplitudes", "0.25,0.325,0.4,0.475,0.55,0.65").split(",")]
    freqs = [float(f) for f in opt(args, "--frequencies", "2.3,2.69,3.1").split(",")]
    heights = [float(h) for h in opt(args, "--heights", "-0.070604").split(",")]
    out_json = opt(args, "--json", None)
    ref_self_collision = opt(args, "--reference-self-collision", "true") == "true"
    perturbs = [int(p) for p in opt(args, "--perturb", "").split(",") if p] or [None]
    sets = []
    while "--set" in args:
        sets.append(opt(args, "--set", None))
    config = model_config(policy)
    for kv in sets:
        k, v = kv.split("=", 1)  # pmtg-fidelity validates the key and its bound
        config[k] = v
    jobs_list = [(config, a, f, h, ref_self_collision, p) for h in heights for f in freqs for a in amps for p in perturbs]
    with cf.ProcessPoolExecutor(jobs) as ex:
        res = list(ex.map(case, jobs_list))
    print(f"# model of {policy} (randomisation dropped){''.join(' --set ' + kv for kv in sets)}; reference self-collision "
          f"{'on' if ref_self_collision else 'off'}; zero action, {SECONDS:g} s, no pushes; speed along x over 3-{SECONDS:g} s")
    print("height | frequency (Hz) | amplitude | perturbation seed | here v (m/s), final yaw | there v, final yaw | there / here")
    for r in res:
        fell = lambda k: " FELL" if r[f"{k}_fell"] else ""
        print(f"{r['height']:+.3f} | {r['frequency']:.2f} | {r['amplitude']:.3f} | {r['perturb'] or '-'} | {r['here_v']:.3f}, {r['here_yaw']:+.2f}{fell('here')} | "
              f"{r['there_v']:.3f}, {r['there_yaw']:+.2f}{fell('there')} | {r['there_v'] / r['here_v'] if r['here_v'] else float('nan'):.2f}", flush=True)
    if perturbs != [None]:
        print("case medians over the perturbation seeds: height | frequency | amplitude | here v | there v | there / here")
        for h in heights:
            for f in freqs:
                for a in amps:
                    rs = [r for r in res if (r["height"], r["frequency"], r["amplitude"]) == (h, f, a)]
                    hv, tv = np.median([r["here_v"] for r in rs]), np.median([r["there_v"] for r in rs])
                    print(f"{h:+.3f} | {f:.2f} | {a:.3f} | {hv:.3f} | {tv:.3f} | {tv / hv:.2f}")
    if out_json:
        Path(out_json).write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
