"""Snapshot size and the cost of save and restore through a local server, against a step:
    cd client-py && python bench/bench_snapshot.py
"""
import time, numpy as np, pmtg_client
with pmtg_client.LocalServer() as srv:
    for env_id, cfg in [("figure-eight", {}), ("minitaur", {})]:
        env = pmtg_client.make(env_id, target=srv.address, seed=1, **cfg)
        env.reset()
        for _ in range(200): env.step(np.zeros(env.action_space.shape, np.float32))
        t = time.perf_counter(); n = 50
        for _ in range(n): snap = env.save_snapshot()
        ts = (time.perf_counter() - t) / n
        t = time.perf_counter()
        for _ in range(n): env.load_snapshot(snap)
        tr = (time.perf_counter() - t) / n
        t = time.perf_counter()
        for _ in range(n): env.step(np.zeros(env.action_space.shape, np.float32))
        st = (time.perf_counter() - t) / n
        print(f"{env_id}: snapshot {len(snap)} bytes; save {ts*1e3:.2f} ms, restore {tr*1e3:.2f} ms, one step {st*1e3:.2f} ms (through the server, grpcio)")
        env.close()
