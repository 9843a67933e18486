"""Is a Dask scheduler there? Answered within a bound, whatever is on the port.

``distributed.Client(address, timeout=...)`` bounds the TCP connection but
not the handshake after it: a server that accepts and never answers (or
any server that is not Dask's) holds it for good. :func:`check_scheduler`
asks first, within ``timeout`` seconds in all: a plain TCP connection (a
port with nothing listening is refused at once, not retried), then Dask's
own handshake and an ``identity`` request on a loop of its own, whose
answer must come from a scheduler (not a worker, not another server).
"""

from __future__ import annotations

import socket
import threading
import time

from blf_drake.scenario.schema import ScenarioError

#: Where the address's host and port are (after ``tcp://`` and the like).
_TCP_SCHEMES = ("tcp", "tls", "ws", "wss")


def check_scheduler(address: str, timeout: float) -> None:
    """Raises :class:`ScenarioError` (one line, naming ``address``) unless a
    Dask scheduler answers at ``address`` within ``timeout`` seconds."""
    start = time.monotonic()
    scheme, _, location = address.rpartition("://")
    if scheme in _TCP_SCHEMES:
        host, _, port = location.rpartition(":")
        _tcp_reaches(address, host.strip("[]"), int(port), timeout)
    left = max(timeout - (time.monotonic() - start), 0.1)
    reply = _identity(address, left, timeout)
    kind = reply.get("type") if isinstance(reply, dict) else None
    if kind != "Scheduler":
        what = f"a Dask {kind.lower()}" if kind in ("Worker", "Nanny") else "a server"
        raise ScenarioError(
            f"--scheduler {address}: {what} answers there, not a Dask scheduler"
        )


def _tcp_reaches(address: str, host: str, port: int, timeout: float) -> None:
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except ConnectionRefusedError:
        raise ScenarioError(
            f"--scheduler {address}: nothing listens there (connection refused)"
        ) from None
    except socket.gaierror as error:
        raise ScenarioError(
            f"--scheduler {address}: unknown host {host} ({error.strerror})"
        ) from None
    except TimeoutError:
        raise ScenarioError(
            f"--scheduler {address}: no answer within {timeout:g} s"
        ) from None
    except OSError as error:
        raise ScenarioError(
            f"--scheduler {address}: {error.strerror or error}"
        ) from None


def _identity(address: str, timeout: float, bound: float) -> object:
    """The server's reply to Dask's handshake and ``identity`` within
    ``timeout`` s (what is left of ``bound``), asked on a thread with its own
    event loop (the caller's may be running already)."""
    # Imported here: every command's argument parser imports dask_pool for
    # its constants, and asyncio (with ssl) would add ~30 ms to each start.
    import asyncio

    outcome: dict = {}

    def ask() -> None:
        try:
            outcome["reply"] = asyncio.run(
                asyncio.wait_for(_ask_identity(address, timeout), timeout)
            )
        except BaseException as error:  # reported below, in the caller's thread
            outcome["error"] = error

    thread = threading.Thread(target=ask, name="scheduler-handshake", daemon=True)
    thread.start()
    thread.join(timeout + 1.0)
    error = outcome.get("error")
    if "reply" in outcome:
        return outcome["reply"]
    if thread.is_alive() or isinstance(error, TimeoutError):
        raise ScenarioError(
            f"--scheduler {address}: no answer to Dask's handshake within "
            f"{bound:g} s (is a Dask scheduler there?)"
        )
    reason = (str(error).strip().splitlines() or [type(error).__name__])[0]
    raise ScenarioError(
        f"--scheduler {address}: no Dask scheduler answers there ({reason[:200]})"
    )


async def _ask_identity(address: str, timeout: float) -> object:
    from distributed.comm import connect
    from distributed.security import Security

    arguments = Security().get_connection_args("client")
    comm = await connect(address, timeout=timeout, **arguments)
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()
