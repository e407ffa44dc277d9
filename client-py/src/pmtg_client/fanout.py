"""One vector env's copies spread over several servers.

`make_vec(..., target=[a, b, c])` or `target="dns:///pmtg.NS.svc.cluster.local:50051"`
(every address the name resolves to) opens one session per server, with the
copies laid out in contiguous blocks (the first `num_envs % k` servers get
one copy more), and steps them all at once, one call per server in flight.
Copy i gets the seeds it would get from one server: a session seed `s` is
`s + i` for copy i, whichever server holds it.

A server that goes away takes its copies' episode state with it, which no
client can restore: the env then raises `errors.ReplicaLostError` naming the
server and its copies, and every later call raises it again. Close the env
and make a new one (the fault-tolerant retry of whole rollouts lives in
`pmtg-ars train --target`, where a rollout can be run again from its seed).
"""
from __future__ import annotations

import socket
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from . import errors
from .connection import Connection, Session, StepResult, check_seed


def parse_dns(target: str) -> tuple[str, int] | None:
    """(host, port) of a `dns:///HOST:PORT` or `dns:HOST:PORT` target, else None."""
    if not target.startswith("dns:"):
        return None
    rest = target[4:]
    if rest.startswith("//"):
        authority, _, rest = rest[2:].partition("/")
        if authority:
            raise errors.InvalidArgumentError(
                f"target {target!r}: a DNS server in the name ({authority!r}) is not supported; "
                "use dns:///HOST:PORT and the system resolver")
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise errors.InvalidArgumentError(f"target {target!r}: expected dns:///HOST:PORT with a port in 1..65535")
    return host.strip("[]"), int(port)


def resolve_targets(target: str | Sequence[str]) -> list[tuple[str, str | None]]:
    """Every server behind `target` (a target or a list of them): (address,
    the DNS name it came from or None), in order, without repeats. A
    `dns:///` name resolves to all its addresses (IPv4 and IPv6)."""
    targets = [target] if isinstance(target, str) else list(target)
    if not targets:
        raise errors.InvalidArgumentError("target: an empty list of servers")
    out: list[tuple[str, str | None]] = []
    for t in targets:
        if not isinstance(t, str) or not t:
            raise errors.InvalidArgumentError(f"target: {t!r} is not a server address")
        dns = parse_dns(t)
        if dns is None:
            found = [(t, None)]
        else:
            host, port = dns
            try:
                infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
            except socket.gaierror as e:
                raise errors.ServerUnavailableError(f"target {t!r}: cannot resolve {host!r}: {e}") from None
            addrs = sorted({(i[0], i[4][0]) for i in infos})
            found = [(f"[{ip}]:{port}" if fam == socket.AF_INET6 else f"{ip}:{port}", host) for fam, ip in addrs]
        out += [f for f in found if f[0] not in {a for a, _ in out}]
    return out


def blocks(num_envs: int, k: int) -> list[tuple[int, int]]:
    """[start, stop) of each of k contiguous blocks of num_envs copies, as even as can be."""
    base, extra = divmod(num_envs, k)
    out, start = [], 0
    for j in range(k):
        n = base + (1 if j < extra else 0)
        out.append((start, start + n))
        start += n
    return out


class FanoutSession:
    """Sessions on several servers behaving as one `Session` of `num_envs` copies."""

    def __init__(self, servers: list[tuple[str, str | None]], env_id: str, num_envs: int, seed: int | None,
                 autoreset: str, config: Mapping[str, Any], timeout: float):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise errors.InvalidArgumentError(f"num_envs: {num_envs!r}; a session needs at least 1 env copy")
        servers = servers[:num_envs]
        self.num_envs = int(num_envs)
        self.blocks = blocks(self.num_envs, len(servers))
        self.addresses = [a for a, _ in servers]
        self.closed = False
        self._lost: errors.ReplicaLostError | None = None
        self._conns: list[Connection] = []
        self._parts: list[Session] = []
        if seed is not None:
            check_seed("seed", seed)
        try:
            for (address, name), (start, _) in zip(servers, self.blocks):
                conn = Connection(address, timeout=timeout, tls_domain=name)
                self._conns.append(conn)
                part_seed = None if seed is None else (seed + start) % 2**64
                self._parts.append(conn.create_session(env_id, num_envs=self.blocks[len(self._parts)][1] - start,
                                                       seed=part_seed, autoreset=autoreset, config=config))
        except BaseException:
            self.close()
            raise
        first = self._parts[0]
        self.spec, self.config, self.autoreset_mode = first.spec, first.config, first.autoreset_mode
        self.id = ",".join(p.id for p in self._parts)
        self.seeds: tuple[int, ...] = tuple(s for p in self._parts for s in p.seeds)
        self._pool = ThreadPoolExecutor(max_workers=len(self._parts), thread_name_prefix="pmtg-fanout")

    def _check(self, call: str) -> None:
        if self.closed:
            raise errors.SessionClosedError(f"{call}: this env is closed (close() was called); make a new one")
        if self._lost is not None:
            raise self._lost

    def _each(self, call: str, fn) -> list[Any]:
        """fn(j, part) on every server at once; a lost server raises ReplicaLostError."""
        self._check(call)
        futures = [self._pool.submit(fn, j, p) for j, p in enumerate(self._parts)]
        out, lost = [], None
        for j, f in enumerate(futures):
            try:
                out.append(f.result())
            except (errors.ServerUnavailableError, errors.DeadlineExceededError, errors.InternalServerError,
                    errors.NotFoundError) as e:
                if isinstance(e, errors.SessionClosedError):
                    raise
                start, stop = self.blocks[j]
                lost = lost or errors.ReplicaLostError(
                    f"{call}: server {self.addresses[j]} is lost ({type(e).__name__}: {e}); it held env copies "
                    f"{start}..{stop - 1} of {self.num_envs}, whose episode state is gone: close this env and make "
                    "a new one", self.addresses[j], list(range(start, stop)))
        if lost is not None:
            self._lost = lost
            raise lost
        return out

    def reset(self, seed: int | None = None, seeds: Sequence[int] | None = None,
              mask: Sequence[bool] | np.ndarray | None = None,
              configs: Sequence[Mapping[str, Any] | None] | None = None) -> tuple[np.ndarray, np.ndarray]:
        if seed is not None:
            check_seed("seed", seed)
        if seeds is not None and len(seeds) != self.num_envs:
            raise errors.InvalidArgumentError(f"seeds: {len(seeds)} seeds for {self.num_envs} env copies")
        if configs is not None and (isinstance(configs, Mapping) or len(configs) != self.num_envs):
            raise errors.InvalidArgumentError(
                f"configs: expected a sequence of {self.num_envs} dicts (one per env copy; None keeps a copy's), "
                f"got {configs!r}")
        m = None if mask is None else np.asarray(mask, dtype=bool)
        if m is not None and m.shape != (self.num_envs,):
            raise errors.InvalidArgumentError(f"mask: shape {m.shape}, expected ({self.num_envs},)")

        def one(j: int, part: Session):
            a, b = self.blocks[j]
            return part.reset(seed=None if seed is None else (seed + a) % 2**64,
                              seeds=None if seeds is None else list(seeds[a:b]),
                              mask=None if m is None else m[a:b],
                              configs=None if configs is None else list(configs[a:b]))

        rs = self._each("reset", one)
        return np.concatenate([r[0] for r in rs]), np.concatenate([r[1] for r in rs])

    @property
    def episode_configs(self) -> list[dict[str, Any]]:
        return [c for p in self._parts for c in p.episode_configs]

    def step(self, actions: np.ndarray) -> StepResult:
        a = np.asarray(actions)
        if a.shape[:1] != (self.num_envs,):
            raise errors.InvalidArgumentError(f"actions: shape {a.shape}, expected ({self.num_envs}, "
                                              f"{self.spec.action.dim})")
        rs: list[StepResult] = self._each("step", lambda j, p: p.step(a[self.blocks[j][0]:self.blocks[j][1]]))

        def finals(field: str, width: int) -> np.ndarray | None:
            if all(getattr(r, field) is None for r in rs):
                return None
            return np.concatenate([getattr(r, field) if getattr(r, field) is not None else
                                   np.zeros((b - a, width), np.float32) for r, (a, b) in zip(rs, self.blocks)])

        return StepResult(
            observations=np.concatenate([r.observations for r in rs]),
            rewards=np.concatenate([r.rewards for r in rs]),
            terminated=np.concatenate([r.terminated for r in rs]),
            truncated=np.concatenate([r.truncated for r in rs]),
            infos=np.concatenate([r.infos for r in rs]),
            final_observations=finals("final_observations", self.spec.observation.dim),
            final_infos=finals("final_infos", len(self.spec.info_keys)),
        )

    def render(self, width: int = 480, height: int = 360,
               env_indices: Sequence[int] | None = None) -> list[np.ndarray]:
        wanted = range(self.num_envs) if env_indices is None else list(env_indices)
        for i, e in enumerate(wanted):
            if isinstance(e, bool) or not isinstance(e, (int, np.integer)) or not 0 <= e < self.num_envs:
                raise errors.InvalidArgumentError(f"env_indices[{i}]: {e!r} is not a copy index in [0, {self.num_envs})")
        frames = self._each("render", lambda j, p: p.render(width, height))
        flat = [f for part in frames for f in part]
        return [flat[e] for e in wanted]

    def snapshot(self, env_index: int = 0) -> tuple[bytes, str]:
        for j, (a, b) in enumerate(self.blocks):
            if isinstance(env_index, (int, np.integer)) and a <= env_index < b:
                self._check("snapshot")
                return self._parts[j].snapshot(int(env_index) - a)
        raise errors.InvalidArgumentError(f"env_index: {env_index!r} is not a copy index in [0, {self.num_envs})")

    def close(self) -> None:
        """Closes every session and connection; servers already gone are skipped."""
        if self.closed:
            return
        self.closed = True
        for p in self._parts:
            try:
                p.close()
            except errors.PmtgError:
                pass
        for c in self._conns:
            c.close()
        pool = getattr(self, "_pool", None)
        if pool is not None:
            pool.shutdown(wait=False)
