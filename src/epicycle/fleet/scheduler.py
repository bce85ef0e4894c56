"""The scheduler a sweep or fleet is given by address: checked before anything is written.

:func:`check_address` parses an address as dask.distributed does (nothing is contacted);
:func:`scheduler_client` connects, after :func:`probe_scheduler` has completed dask's handshake
within :data:`CONNECT_TIMEOUT_S`. Either refuses with a :class:`~epicycle.errors.ConfigError`
whose ``parameter`` is ``"scheduler"``. Security (TLS) comes from dask's configuration, as for any
``distributed.Client``.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from typing import Any

from epicycle.errors import ConfigError

#: How long (s) a scheduler given by address has to answer before the run is refused.
CONNECT_TIMEOUT_S = 5.0

#: Worker processes of the embedded cluster, at most, per core (one case holds one core).
WORKERS_PER_CORE = 4


def max_workers() -> int:
    """The most worker processes the embedded cluster starts: :data:`WORKERS_PER_CORE` per core."""
    return WORKERS_PER_CORE * (os.cpu_count() or 1)


#: The address schemes whose addresses are ``HOST:PORT``, checked as such.
HOST_PORT_SCHEMES = ("tcp", "tls", "ws", "wss")


def check_address(address: object) -> str:
    """``address`` if it is a dask scheduler address (``tcp://HOST:PORT``, ``tls://…``, or
    ``HOST:PORT``), as dask.distributed parses it; nothing is contacted.

    Raises
    ------
    ConfigError
        A malformed address (``parameter="scheduler"``): no port, a port that is not a number or
        out of range, an unknown scheme, no host, blanks.

    Examples
    --------
    >>> check_address("tcp://10.0.0.5:8786")
    'tcp://10.0.0.5:8786'
    >>> try:
    ...     check_address("tcp://head:port")
    ... except ConfigError as err:
    ...     print(err)
    'tcp://head:port' is not a scheduler address (the port is not a number); expected like tcp://HOST:8786
    """
    from distributed.comm.addressing import get_address_host_port, parse_address
    from distributed.comm.registry import get_backend

    def bad(why: str) -> ConfigError:
        return ConfigError(
            f"{address!r} is not a scheduler address ({why}); expected like tcp://HOST:8786",
            parameter="scheduler",
        )

    if not isinstance(address, str) or not address.strip():
        raise bad("empty" if isinstance(address, str) else f"a {type(address).__name__}, not text")
    if any(c.isspace() for c in address):
        raise bad("it contains blanks")
    try:
        scheme, _ = parse_address(address)
        get_backend(scheme)
    except (ValueError, TypeError) as err:
        raise bad(str(err)) from None
    if scheme not in HOST_PORT_SCHEMES:  # ucx, inproc: dask's connection will tell
        return address
    try:
        host, port = get_address_host_port(address)
    except (ValueError, TypeError) as err:
        raise bad("the port is not a number" if "int()" in str(err) else str(err)) from None
    if not host:
        raise bad("no host")
    if not 0 < port < 65536:
        raise bad(f"port {port} outside 1…65535")
    return address


def probe_scheduler(address: str, timeout: float) -> None:
    """Connect to ``address``, complete dask's handshake and ask what answers, within ``timeout`` s
    in all (dask's own connect bounds the connection, not the handshake: a port that accepts and
    stays silent would hold a client for ever). Runs in a thread of its own, so also under a
    running event loop.

    Raises
    ------
    ConfigError
        Nothing answered as dask does in time, the connection failed, or what answers is not a
        scheduler (a worker's address) — ``parameter="scheduler"``.
    """
    import asyncio
    import threading

    from distributed.comm import connect as dask_connect
    from distributed.security import Security

    args = Security().get_connection_args("client")  # TLS as dask's configuration sets it
    failure: list[BaseException] = []
    kind: list[str] = []

    async def handshake() -> None:
        comm = await dask_connect(address, timeout=timeout, **args)
        try:  # what answers: a scheduler, or a worker or nanny (whose address one may confuse)
            await comm.write({"op": "identity", "reply": True})
            reply = await comm.read()
            kind.append(str(reply.get("type", "")) if isinstance(reply, dict) else "")
        finally:
            await comm.close()

    def attempt() -> None:
        try:
            asyncio.run(asyncio.wait_for(handshake(), timeout))
        except BaseException as err:
            failure.append(err)

    thread = threading.Thread(target=attempt, name="epicycle-scheduler-probe", daemon=True)
    thread.start()
    thread.join(timeout + 2.0)
    if thread.is_alive() or failure:
        err = failure[0] if failure else TimeoutError()
        reason = (str(err).strip().splitlines() or [""])[0]
        timed_out = isinstance(err, TimeoutError) or reason.startswith("Timed out")
        why = "" if timed_out else f" ({type(err).__name__}: {reason[:160]})".replace(": )", ")")
        raise ConfigError(
            f"no dask scheduler answers at {address} within {timeout:g} s{why}", parameter="scheduler"
        )
    if not kind[0].endswith("Scheduler"):
        what = f"a dask {kind[0]}" if kind[0] else "something that is not dask"
        raise ConfigError(f"{what} answers at {address}, not a scheduler", parameter="scheduler")


@contextlib.contextmanager
def scheduler_client(address: str) -> Iterator[Any]:
    """A client of the scheduler at ``address`` (closed on exit); a scheduler that does not answer
    within :data:`CONNECT_TIMEOUT_S` is a :class:`ConfigError` (``parameter="scheduler"``, see
    :func:`probe_scheduler`). TLS and the rest of the security settings come from dask's
    configuration, as for any client."""
    from distributed import Client

    timeout = CONNECT_TIMEOUT_S
    probe_scheduler(check_address(address), timeout)
    try:
        client = Client(address, timeout=f"{timeout}s")
    except Exception as err:  # it answered the probe but not as a scheduler
        reason = (str(err).strip().splitlines() or [type(err).__name__])[0]
        raise ConfigError(f"{address}: not a dask scheduler ({reason})", parameter="scheduler") from None
    with client:
        yield client
