"""A small HTTP/1.1 client on asyncio streams, for load benchmarks whose client shares the machine with the server.

httpx's asynchronous client cost about 4-5 ms of CPU per placement of ``load_placements.py`` (its request and
connection-pool machinery, and decoding the answers with the standard ``json``), a third of what the server
itself spends: on a 2-core machine that measures the client. This one sends each request on a kept-alive
connection to the server (one per request in flight, reused afterwards) and reads the answer by its
Content-Length; every answer of vtlab's API has one. JSON is encoded and decoded with orjson. It is still real
HTTP over TCP: the server cannot tell it from a browser's requests.
"""

from __future__ import annotations

import asyncio
import time
from typing import Any
from urllib.parse import urlsplit

import orjson


class HttpError(Exception):
    """The request got no complete HTTP answer (a reset or closed connection, a timeout, a malformed answer)."""


class Response:
    def __init__(self, status_code: int, content: bytes):
        self.status_code, self.content = status_code, content

    def json(self) -> Any:
        return orjson.loads(self.content)

    @property
    def text(self) -> str:
        return self.content.decode("utf-8", "replace")


class _Connection:
    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter):
        self.reader, self.writer, self.used = reader, writer, time.monotonic()

    def close(self) -> None:
        self.writer.close()


class Client:
    """POSTs JSON to ``http://host:port`` bases, keeping idle connections for ``keepalive_expiry`` seconds (give
    them up before the server does, or a request sent as the server closes the connection meets a reset)."""

    def __init__(self, timeout: float = 30.0, keepalive_expiry: float = 20.0):
        self.timeout, self.expiry = timeout, keepalive_expiry
        self._idle: dict[tuple[str, int], list[_Connection]] = {}

    async def _connect(self, host: str, port: int) -> _Connection:
        idle = self._idle.setdefault((host, port), [])
        now = time.monotonic()
        while idle:
            conn = idle.pop()
            if now - conn.used < self.expiry and not conn.reader.at_eof():
                return conn
            conn.close()
        reader, writer = await asyncio.open_connection(host, port)
        return _Connection(reader, writer)

    async def post(self, url: str, json: object) -> Response:
        parts = urlsplit(url)
        host, port = parts.hostname or "127.0.0.1", parts.port or 80
        body = orjson.dumps(json)
        head = (f"POST {parts.path} HTTP/1.1\r\nHost: {host}:{port}\r\nContent-Type: application/json\r\n"
                f"Content-Length: {len(body)}\r\n\r\n").encode("ascii")
        try:
            async with asyncio.timeout(self.timeout):
                conn = await self._connect(host, port)
                try:
                    conn.writer.write(head + body)
                    status, length, close = self._head(await conn.reader.readuntil(b"\r\n\r\n"))
                    content = await conn.reader.readexactly(length)
                except BaseException:
                    conn.close()
                    raise
        except (OSError, asyncio.IncompleteReadError, asyncio.LimitOverrunError, TimeoutError, ValueError) as exc:
            raise HttpError(f"{type(exc).__name__}: {exc}") from None
        if close:
            conn.close()
        else:
            conn.used = time.monotonic()
            self._idle[(host, port)].append(conn)
        return Response(status, content)

    @staticmethod
    def _head(raw: bytes) -> tuple[int, int, bool]:
        lines = raw.decode("latin-1").split("\r\n")
        status = int(lines[0].split(" ", 2)[1])
        length, close = None, False
        for line in lines[1:]:
            name, _, value = line.partition(":")
            name = name.strip().lower()
            if name == "content-length":
                length = int(value)
            elif name == "connection" and value.strip().lower() == "close":
                close = True
            elif name == "transfer-encoding":
                raise ValueError(f"answer with Transfer-Encoding {value.strip()}: this client reads Content-Length only")
        if length is None:
            raise ValueError("answer without Content-Length")
        return status, length, close

    async def aclose(self) -> None:
        for conns in self._idle.values():
            for conn in conns:
                conn.close()
        self._idle.clear()
