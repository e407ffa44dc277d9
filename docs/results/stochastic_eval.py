"""Evaluate saved Minitaur PPO models with the stochastic policy (as PPO trains), seeds 10000-10002.

    python docs/results/stochastic_eval.py RUNS_DIR OUT_JSON   (needs ./training installed: stable-baselines3)
"""
import json, sys, numpy as np, torch
from stable_baselines3 import PPO
import pmtg_client
torch.manual_seed(0)
out = {}
with pmtg_client.LocalServer() as srv:
    for c in ["pmtg", "reactive"]:
        model = PPO.load(f"{sys.argv[1]}/{c}-seed0/model.zip", device="cpu")
        env = pmtg_client.make("minitaur", target=srv.address, controller=c, normalize_actions=False)
        rets, errs, falls = [], [], 0
        for s in [10000, 10001, 10002]:
            obs, _ = env.reset(seed=s)
            tot, n, err = 0.0, 0, 0.0
            while True:
                a, _ = model.predict(obs, deterministic=False)
                obs, r, term, trunc, info = env.step(a)
                tot += r; n += 1; err += abs(info["forward_speed"] - info["target_speed"])
                if term or trunc:
                    falls += int(term); break
            rets.append(tot); errs.append(err / n)
        env.close()
        out[c] = {"mean_return": float(np.mean(rets)), "mean_abs_speed_error": float(np.mean(errs)), "falls": falls}
        print(c, out[c])
json.dump(out, open(sys.argv[2], "w"), indent=2)
