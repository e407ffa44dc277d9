#!/usr/bin/env python3
"""One Python env stepping the figure-eight through pmtg against dm_env_rpc, in one run.

    pip install dm-env-rpc ./client-py [./client-py/native]      # a bench venv, not the client's deps
    python client-py/bench/bench_vs_dm_env_rpc.py [--steps 20000] [--repeats 3]

Both servers run on this machine over loopback TCP. The dm_env_rpc side is a
Python server (dm_env_rpc's own gRPC service, the usual way to serve an env
with it) hosting the same problem with the same payload: a 4-float
observation, a 4-float action, a float reward, one world; its client is
dm_env_rpc's `DmEnvAdaptor` (a `dm_env.Environment`). The pmtg side is
`pmtg_client.make("figure-eight")` (a `gymnasium.Env`, info dict included)
against `pmtg-server` with the transport in $PMTG_TRANSPORT (native when
installed). The loop is the same for both: one `step` per iteration, timed
one by one. Prints steps/s, p50 and p99 per step, and the ratio, per repeat.
"""
from __future__ import annotations

import argparse
import math
import threading
import traceback
from concurrent import futures

import grpc
import numpy as np
from dm_env_rpc.v1 import connection as dm_connection
from dm_env_rpc.v1 import dm_env_adaptor, dm_env_rpc_pb2, dm_env_rpc_pb2_grpc, tensor_utils
from google.rpc import status_pb2

import pmtg_client
from bench_client import measure  # the same timed loop as bench_client.py (this folder)

TAU = 2 * math.pi


class FigureEight:
    """The figure-eight's point dynamics (envs/src/figure_eight.rs, reactive form)."""

    def __init__(self):
        self.k, self.pos = 0, np.zeros(2)

    def target(self):
        p = TAU * self.k / 100
        return np.array([0.8 * math.sin(p), 0.3 * math.sin(p) * math.cos(p)])

    def step(self, a):
        d = np.clip(a[:2], -1, 1) - self.pos
        n = float(np.hypot(*d))
        self.pos = np.clip(self.pos + d * (min(1.0, 0.2 / n) if n > 0 else 1.0), -1, 1)
        self.k += 1
        obs = np.array([self.pos[0], self.pos[1], math.sin(TAU * self.k / 100), math.cos(TAU * self.k / 100)], np.float32)
        return obs, -float(np.hypot(*(self.pos - self.target())))


def _spec(name, n):
    return dm_env_rpc_pb2.TensorSpec(name=name, shape=[n] if n else [], dtype=dm_env_rpc_pb2.DataType.FLOAT)


def _fill_specs(specs):
    specs.actions[1].CopyFrom(_spec("action", 4))
    specs.observations[1].CopyFrom(_spec("observation", 4))
    specs.observations[2].CopyFrom(_spec("reward", 0))


class Service(dm_env_rpc_pb2_grpc.EnvironmentServicer):
    """A minimal dm_env_rpc server: one world, the figure-eight."""

    def Process(self, request_iterator, context):  # noqa: N802 (gRPC's name)
        env = None
        for request in request_iterator:
            response = dm_env_rpc_pb2.EnvironmentResponse()
            try:
                kind = request.WhichOneof("payload")
                if kind == "create_world":
                    response.create_world.world_name = "figure-eight"
                elif kind == "join_world":
                    env = FigureEight()
                    _fill_specs(response.join_world.specs)
                elif kind == "step":
                    # DmEnvAdaptor.reset sends one step without actions.
                    acts = request.step.actions
                    action = tensor_utils.unpack_tensor(acts[1]) if 1 in acts else np.zeros(4, np.float32)
                    obs, reward = env.step(action)
                    out = response.step
                    out.state = dm_env_rpc_pb2.EnvironmentStateType.RUNNING
                    for uid in request.step.requested_observations:
                        out.observations[uid].CopyFrom(tensor_utils.pack_tensor(obs if uid == 1 else np.float32(reward)))
                elif kind == "reset":
                    env = FigureEight()
                    _fill_specs(response.reset.specs)
                elif kind == "reset_world":
                    response.reset_world.SetInParent()
                elif kind == "leave_world":
                    response.leave_world.SetInParent()
                elif kind == "destroy_world":
                    response.destroy_world.SetInParent()
                else:
                    raise RuntimeError(f"unsupported request {kind}")
            except Exception as e:  # report, as dm_env_rpc servers do
                response.error.CopyFrom(status_pb2.Status(code=13, message=traceback.format_exc()))
            yield response


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--server-arg", action="append", default=[], metavar="ARG",
                    help="an extra pmtg-server argument (repeatable), e.g. --server-arg=--stream-spin-us=100")
    args = ap.parse_args()

    server = grpc.server(futures.ThreadPoolExecutor(max_workers=2))
    dm_env_rpc_pb2_grpc.add_EnvironmentServicer_to_server(Service(), server)
    port = server.add_insecure_port("127.0.0.1:0")
    server.start()
    channel = grpc.insecure_channel(f"127.0.0.1:{port}")
    dm_conn = dm_connection.Connection(channel)
    dm_env, _ = dm_env_adaptor.create_and_join_world(dm_conn, create_world_settings={}, join_world_settings={})
    dm_env.reset()

    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, size=(1024, 4)).astype(np.float32)
    with pmtg_client.LocalServer(args=args.server_arg) as srv:
        env = pmtg_client.make("figure-eight", target=srv.address, seed=0, controller="pmtg", episode_steps=1_000_000)
        env.reset()
        print(f"pmtg transport: {env._conn.transport}")
        for r in range(args.repeats):
            d = measure(lambda a: dm_env.step({"action": a}), acts, args.steps)
            p = measure(env.step, acts, args.steps)
            print(f"repeat {r + 1}: dm_env_rpc {d[0]:7.0f} steps/s p50 {d[1]:6.1f} us p99 {d[2]:6.1f} us | "
                  f"pmtg {p[0]:7.0f} steps/s p50 {p[1]:6.1f} us p99 {p[2]:6.1f} us | ratio {p[0] / d[0]:.2f}x",
                  flush=True)
        env.close()
    dm_env.close()
    channel.close()
    server.stop(None)


if __name__ == "__main__":
    threading.current_thread().name = "bench"
    main()
