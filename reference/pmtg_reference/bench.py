"""Control steps per second, side by side in one run, alternating:

    python -m pmtg_reference.bench [--steps 2000] [--repeats 3] [--json out.json]

* the reference: MinitaurGymEnv (accurate motor model, 2 ms physics, 10 ms
  control) stepping this project's walk TG commands, one process, one core,
  two ways: its physics alone (`Minitaur.Step`'s five physics steps, the
  stricter yardstick) and its whole `env.step` (the physics plus its
  observation, reward and termination, as this project's env step has them);
* this project's matched model in-process on one thread (`pmtg-fidelity
  bench`), and the same without self-collision, and the pre-suite model.

Both sides run the same open-loop walk; ratios come from the same repeat.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

from . import experiments as X
from . import ours

LEGACY = {"self_collision": False, "foot_shape": "capsule", "chain_layout": "mirrored", "rotor_inertia_quirk": False,
          "friction_model": "simplified", "ground_contact_frequency": 60,
          "contact_prediction_distance": 0.02}
VARIANTS = {"matched model": {}, "matched, self-collision off": {"self_collision": False}, "pre-suite model": LEGACY}


def reference_steps_per_second(targets, steps: int) -> float:
    env = X.make_reference()
    m = env.minitaur
    t0 = time.perf_counter()
    for k in range(steps):
        row = targets[k % len(targets)]
        for _ in range(env._action_repeat):
            X._physics_step(m, row)
    secs = time.perf_counter() - t0
    env.close()
    return steps / secs


def reference_env_steps_per_second(targets, steps: int) -> float:
    """The same commands through MinitaurGymEnv's own `step` (motor-angle
    actions), the episode reset if it ends."""
    env = X.make_reference()
    env.reset()
    t0 = time.perf_counter()
    for k in range(steps):
        _, _, done, _ = env.step(targets[k % len(targets)])
        if done:
            env.reset()
    secs = time.perf_counter() - t0
    env.close()
    return steps / secs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    targets = [r["targets"] for r in ours.trace(config={"pushes": False, "episode_seconds": 10.0})["rows"]]
    results = {"reference": [], "reference env.step": [], **{k: [] for k in VARIANTS}}
    for rep in range(a.repeats):
        results["reference"].append(reference_steps_per_second(targets, a.steps))
        results["reference env.step"].append(reference_env_steps_per_second(targets, a.steps))
        for name, cfg in VARIANTS.items():
            results[name].append(ours.run("bench", "--steps", str(a.steps * 5), config=dict(cfg, pushes=False))["steps_per_second"])
        print(f"repeat {rep + 1}: " + ", ".join(f"{k} {v[-1]:.0f}" for k, v in results.items()), file=sys.stderr, flush=True)
    med = {k: statistics.median(v) for k, v in results.items()}
    print("| simulator | control steps/s, one core (median of %d) | vs reference physics | vs reference env.step |"
          % a.repeats)
    print("|---|---|---|---|")
    for k, v in med.items():
        print(f"| {k} | {v:,.0f} ({min(results[k]):,.0f}-{max(results[k]):,.0f}) | {v / med['reference']:.1f}x"
              f" | {v / med['reference env.step']:.1f}x |")
    print(f"\nself-collision costs {100 * (1 - med['matched model'] / med['matched, self-collision off']):.0f}% of the matched model's speed")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"runs": results, "median": med}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
