"""A Foxglove WebSocket client for the tests, on the ``websockets`` package: the handshake with the
SDK's subprotocol, the server's advertisements, subscriptions and the binary ``MessageData``."""

from __future__ import annotations

import asyncio
import json
import socket
import struct
from typing import Any

import websockets
from websockets.asyncio.client import ClientConnection
from websockets.typing import Subprotocol

SUBPROTOCOL = "foxglove.sdk.v1"
#: MessageData: opcode 1, subscription id u32, log time u64 (little endian), then the payload.
_HEAD = struct.Struct("<BIQ")


class Viewer:
    """One connection: what the server advertised, and the data it sent, by topic."""

    def __init__(self, ws: ClientConnection, info: dict[str, Any]) -> None:
        self.ws = ws
        self.info = info
        self.channels: dict[int, dict[str, Any]] = {}  # id -> advertised channel
        self.subs: dict[int, str] = {}  # subscription id -> topic
        self.messages: list[tuple[str, int, dict[str, Any]]] = []  # topic, log time, message

    @classmethod
    async def connect(cls, url: str, *, rcvbuf: int | None = None, **kw: Any) -> Viewer:
        """Connect; ``rcvbuf`` sets the socket's receive buffer first (a viewer that stops
        reading then fills the server's side within seconds)."""
        if rcvbuf is not None:
            host, port = url.removeprefix("ws://").rsplit(":", 1)
            sock = socket.socket()
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
            sock.setblocking(False)
            await asyncio.get_running_loop().sock_connect(sock, (host, int(port)))
            kw["sock"] = sock
        ws = await websockets.connect(url, subprotocols=[Subprotocol(SUBPROTOCOL)],
                                      compression="deflate", **kw)
        assert ws.subprotocol == SUBPROTOCOL
        info = json.loads(await asyncio.wait_for(ws.recv(), 10))
        assert info["op"] == "serverInfo", info
        return cls(ws, info)

    def topics(self) -> dict[str, dict[str, Any]]:
        return {c["topic"]: c for c in self.channels.values()}

    def _text(self, raw: str) -> None:
        msg = json.loads(raw)
        if msg["op"] == "advertise":
            for c in msg["channels"]:
                self.channels[c["id"]] = c
        elif msg["op"] == "unadvertise":
            for i in msg["channelIds"]:
                self.channels.pop(i, None)

    def _binary(self, raw: bytes) -> None:
        op, sub, t_ns = _HEAD.unpack_from(raw)
        assert op == 1, op
        self.messages.append((self.subs[sub], t_ns, json.loads(raw[_HEAD.size:])))

    async def pump(self, seconds: float, subscribe: bool = True) -> None:
        """Read for ``seconds``, subscribing to every channel as it is advertised."""
        loop = asyncio.get_running_loop()
        t_end = loop.time() + seconds
        while (left := t_end - loop.time()) > 0:
            try:
                raw = await asyncio.wait_for(self.ws.recv(), left)
            except TimeoutError:
                break
            if isinstance(raw, str):
                self._text(raw)
                if subscribe:
                    await self.subscribe_all()
            else:
                self._binary(raw)

    async def subscribe_all(self) -> None:
        new = [c for c in self.channels.values() if c["id"] not in self.subs]
        if not new:
            return
        for c in new:
            self.subs[c["id"]] = c["topic"]  # the subscription id is the channel id
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": c["id"], "channelId": c["id"]} for c in new]}))

    async def close(self) -> None:
        await self.ws.close()
