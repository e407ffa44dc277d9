"""RLlib's PPO on pmtg envs, its env runners in Ray worker processes.

    pmtg-server --listen 127.0.0.1:50051 &
    python client-py/examples/rllib_ppo.py --target 127.0.0.1:50051 --env pmtg/FigureEight-v0 \
        --env-runners 2 --iterations 20

On a cluster, start Ray there (`ray start --head`, `ray start --address=...`)
and pass `--address auto` and a target every worker reaches, e.g.
`--target dns:///pmtg.pmtg.svc.cluster.local:50051` (the headless Service of
deploy/kubernetes). Needs the `ray` extra: pip install "./client-py[ray]".
"""
from __future__ import annotations

import argparse
import math
import time

import pmtg_client.rllib


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--target", default="127.0.0.1:50051", help="pmtg server(s): HOST:PORT, a comma list, or dns:///NAME:PORT")
    p.add_argument("--env", default="pmtg/FigureEight-v0", help="Gymnasium id (pmtg/FigureEight-v0 or pmtg/Minitaur-v0)")
    p.add_argument("--config", action="append", default=[], metavar="KEY=VALUE", help="env config key (repeatable)")
    p.add_argument("--env-runners", type=int, default=2, help="env-runner worker processes (default 2)")
    p.add_argument("--envs-per-runner", type=int, default=1)
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--batch", type=int, default=2000, help="env steps per training iteration")
    p.add_argument("--address", default=None, help="Ray cluster address (default: start a local one)")
    p.add_argument("--num-cpus", type=int, default=None, help="logical CPUs of a local Ray cluster")
    p.add_argument("--step-log-dir", default=None, help="each env writes what it stepped here (JSON)")
    p.add_argument("--seed", type=int, default=0)
    return p.parse_args(argv)


def value(text: str):
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text.lower(), text)


def build(args):
    from ray.rllib.algorithms.ppo import PPOConfig

    targets = args.target.split(",")
    env_config = {"env": args.env, "target": targets if len(targets) > 1 else targets[0]}
    for kv in args.config:
        k, sep, v = kv.partition("=")
        if not sep:
            raise SystemExit(f"--config {kv!r}: expected KEY=VALUE")
        env_config[k] = value(v)
    if args.step_log_dir:
        env_config["step_log_dir"] = args.step_log_dir
    return (PPOConfig()
            .environment(pmtg_client.rllib.register(), env_config=env_config)
            .framework("torch")
            .env_runners(num_env_runners=args.env_runners, num_envs_per_env_runner=args.envs_per_runner,
                         num_cpus_per_env_runner=1)
            .learners(num_learners=0)
            .training(train_batch_size_per_learner=args.batch, minibatch_size=max(64, args.batch // 4),
                      num_epochs=4, lr=3e-4, gamma=0.99)
            .debugging(seed=args.seed)
            .build_algo())


def main(argv=None) -> list[dict]:
    import ray

    args = parse_args(argv)
    ray.init(address=args.address, num_cpus=args.num_cpus, include_dashboard=False, log_to_driver=False)
    try:
        algo = build(args)
        rows = []
        t0 = time.monotonic()
        for i in range(args.iterations):
            r = algo.train()
            er = r.get("env_runners", {})
            row = {"iteration": i + 1, "env_steps": er.get("num_env_steps_sampled_lifetime", float("nan")),
                   "episode_return_mean": er.get("episode_return_mean", float("nan")),
                   "episodes": er.get("num_episodes_lifetime", 0), "wall_s": time.monotonic() - t0}
            rows.append(row)
            ret = row["episode_return_mean"]
            print(f"iteration {row['iteration']}: {row['env_steps']} env steps, {row['episodes']} episodes, "
                  f"mean return {ret:.2f}" if not math.isnan(ret) else f"iteration {row['iteration']}: no episode yet",
                  f"({row['wall_s']:.0f} s)", flush=True)
        algo.stop()
        return rows
    finally:
        ray.shutdown()


if __name__ == "__main__":
    main()
