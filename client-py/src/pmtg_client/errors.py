"""Typed exceptions for pmtg RPC failures.

Every server error is a gRPC status whose message names the field, the value
and the bound; the exception carries that message and the status code.
"""
from __future__ import annotations

import grpc


class PmtgError(Exception):
    """Base class of every pmtg client error."""

    code: grpc.StatusCode | None = None

    def __init__(self, message: str, code: grpc.StatusCode | None = None):
        super().__init__(message)
        self.message = message
        if code is not None:
            self.code = code


class InvalidArgumentError(PmtgError, ValueError):
    """A request field is out of its bounds (bad config, action shape, NaN, ...)."""

    code = grpc.StatusCode.INVALID_ARGUMENT


class NotFoundError(PmtgError, KeyError):
    """Unknown environment id, or a session that is unknown, closed or reaped."""

    code = grpc.StatusCode.NOT_FOUND

    def __str__(self) -> str:  # KeyError would quote the message
        return self.message


class SessionClosedError(NotFoundError):
    """A call on an env or session that this client has closed (on every
    transport: the call never reaches the server)."""


class FailedPreconditionError(PmtgError, RuntimeError):
    """The call is not valid now (step before reset, protocol mismatch, ...)."""

    code = grpc.StatusCode.FAILED_PRECONDITION


class ResourceExhaustedError(PmtgError, RuntimeError):
    """A server limit is reached (too many sessions, message too large)."""

    code = grpc.StatusCode.RESOURCE_EXHAUSTED


class ServerUnavailableError(PmtgError, ConnectionError):
    """The server cannot be reached, or is shutting down."""

    code = grpc.StatusCode.UNAVAILABLE


class ReplicaLostError(ServerUnavailableError):
    """One of the servers a vector env spreads its copies over went away (or
    lost the session) mid-episode: its copies' state is gone, so the env
    cannot go on. `target` names the server, `env_indices` its copies."""

    def __init__(self, message: str, target: str, env_indices: list[int]):
        super().__init__(message)
        self.target, self.env_indices = target, env_indices


class DeadlineExceededError(PmtgError, TimeoutError):
    """The call did not complete within its deadline."""

    code = grpc.StatusCode.DEADLINE_EXCEEDED


class InternalServerError(PmtgError, RuntimeError):
    """A server bug; the session involved has been closed."""

    code = grpc.StatusCode.INTERNAL


class UnauthenticatedError(PmtgError, PermissionError):
    """The server requires a bearer token and the call had none, or a wrong one
    (pass `token=` to Connection, or set $PMTG_AUTH_TOKEN)."""

    code = grpc.StatusCode.UNAUTHENTICATED


class ProtocolError(PmtgError, RuntimeError):
    """The server speaks an incompatible protocol or sent malformed data."""


_BY_CODE = {
    cls.code: cls
    for cls in (InvalidArgumentError, NotFoundError, FailedPreconditionError, ResourceExhaustedError,
                ServerUnavailableError, DeadlineExceededError, InternalServerError, UnauthenticatedError)
}


def from_rpc_error(err: grpc.RpcError, target: str) -> PmtgError:
    """Turns a grpc.RpcError into the matching typed exception."""
    code = err.code() if hasattr(err, "code") else None
    details = err.details() if hasattr(err, "details") else str(err)
    return from_status(code, details, target)


def from_status(code: grpc.StatusCode | None, details: str, target: str) -> PmtgError:
    """The typed exception for a status code and message."""
    cls = _BY_CODE.get(code, PmtgError)
    if cls is ServerUnavailableError:
        details = f"pmtg server at {target} is unavailable: {details}"
    elif cls is DeadlineExceededError:
        details = f"call to pmtg server at {target} exceeded its deadline: {details}"
    return cls(details or str(code), code)
