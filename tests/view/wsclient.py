"""A small RFC 6455 WebSocket client and HTTP helpers, standard library only, for the live view
tests (they talk to `ground --view` and to Chromium's DevTools protocol with it). Written from
the RFC: the opening handshake (section 4.1, Sec-WebSocket-Accept checked), client frames masked
(5.3), text, close, ping/pong and continuation frames (5.4, 5.5)."""

import base64
import hashlib
import os
import re
import socket
import struct
import time

GUID = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11"


def http_get(host, port, target, headers=None, timeout=5.0):
    """One GET; returns (status, headers dict (lower-case names), body bytes)."""
    s = socket.create_connection((host, port), timeout=timeout)
    try:
        h = {"Host": f"{host}:{port}", "Connection": "close"}
        h.update(headers or {})
        req = f"GET {target} HTTP/1.1\r\n" + "".join(f"{k}: {v}\r\n" for k, v in h.items()) + "\r\n"
        s.sendall(req.encode())
        data = b""
        # To the end of the body: its Content-Length when given (some servers keep the
        # connection open whatever "Connection: close" asked), else the connection's end.
        while True:
            head, sep, body = data.partition(b"\r\n\r\n")
            if sep:
                m = re.search(rb"(?im)^content-length:\s*(\d+)", head)
                if m and len(body) >= int(m.group(1)):
                    break
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    finally:
        s.close()
    head, _, body = data.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    status = int(lines[0].split()[1])
    hdrs = {}
    for line in lines[1:]:
        k, _, v = line.partition(":")
        hdrs[k.strip().lower()] = v.strip()
    return status, hdrs, body


class HandshakeError(Exception):
    def __init__(self, status, body):
        super().__init__(f"WebSocket handshake refused: HTTP {status}")
        self.status = status
        self.body = body


class WebSocket:
    def __init__(self, host, port, target, origin=None, timeout=5.0, rcvbuf=None):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        if rcvbuf:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self.sock.settimeout(timeout)
        self.sock.connect((host, port))
        key = base64.b64encode(os.urandom(16)).decode()
        h = {"Host": f"{host}:{port}", "Upgrade": "websocket", "Connection": "Upgrade",
             "Sec-WebSocket-Key": key, "Sec-WebSocket-Version": "13"}
        if origin:
            h["Origin"] = origin
        req = f"GET {target} HTTP/1.1\r\n" + "".join(f"{k}: {v}\r\n" for k, v in h.items()) + "\r\n"
        self.sock.sendall(req.encode())
        self.buf = b""
        while b"\r\n\r\n" not in self.buf:
            chunk = self.sock.recv(4096)
            if not chunk:
                break
            self.buf += chunk
        head, _, self.buf = self.buf.partition(b"\r\n\r\n")
        lines = head.decode("latin-1").split("\r\n")
        status = int(lines[0].split()[1]) if lines and len(lines[0].split()) > 1 else 0
        hdrs = {}
        for line in lines[1:]:
            k, _, v = line.partition(":")
            hdrs[k.strip().lower()] = v.strip()
        if status != 101:
            body = self.buf
            self.sock.close()
            raise HandshakeError(status, body)
        want = base64.b64encode(hashlib.sha1((key + GUID).encode()).digest()).decode()
        if hdrs.get("sec-websocket-accept") != want:
            raise RuntimeError("bad Sec-WebSocket-Accept")
        self.closed = False
        self.message, self.msg_opcode = b"", None

    def _send_frame(self, opcode, payload):
        mask = os.urandom(4)
        n = len(payload)
        head = bytes([0x80 | opcode])
        if n < 126:
            head += bytes([0x80 | n])
        elif n < 65536:
            head += bytes([0x80 | 126]) + struct.pack("!H", n)
        else:
            head += bytes([0x80 | 127]) + struct.pack("!Q", n)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self.sock.sendall(head + mask + masked)

    def send_text(self, text):
        self._send_frame(0x1, text.encode())

    def _frame(self):
        """One whole frame from the buffer (fin, opcode, payload), or None when it is not all
        there yet: a timeout while waiting never leaves half a frame consumed."""
        b = self.buf
        if len(b) < 2:
            return None
        n, at = b[1] & 0x7F, 2
        if b[1] & 0x80:
            raise RuntimeError("a server frame is masked (RFC 6455 5.1)")
        if n == 126:
            if len(b) < 4:
                return None
            n, at = struct.unpack("!H", b[2:4])[0], 4
        elif n == 127:
            if len(b) < 10:
                return None
            n, at = struct.unpack("!Q", b[2:10])[0], 10
        if len(b) < at + n:
            return None
        self.buf = b[at + n:]
        return b[0] & 0x80, b[0] & 0x0F, b[at:at + n]

    def recv(self, timeout=None):
        """The next text or binary message (str or bytes); None when the server closed.
        Raises socket.timeout when none comes within `timeout`."""
        if timeout is not None:
            self.sock.settimeout(timeout)
        while True:
            f = self._frame()
            if f is None:
                chunk = self.sock.recv(65536)
                if not chunk:
                    return None
                self.buf += chunk
                continue
            fin, opcode, payload = f
            if opcode == 0x8:  # close: answer it
                if not self.closed:
                    self.closed = True
                    try:
                        self._send_frame(0x8, payload[:2])
                    except OSError:
                        pass
                return None
            if opcode == 0x9:
                self._send_frame(0xA, payload)
                continue
            if opcode == 0xA:
                continue
            if opcode in (0x1, 0x2):
                self.msg_opcode, self.message = opcode, payload
            elif opcode == 0x0:
                self.message += payload
            if fin:
                m, self.message = self.message, b""
                return m.decode() if self.msg_opcode == 0x1 else m

    def close(self):
        try:
            if not self.closed:
                self._send_frame(0x8, struct.pack("!H", 1000))
        except OSError:
            pass
        self.sock.close()


def wait_for(predicate, timeout, step=0.05):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = predicate()
        if v:
            return v
        time.sleep(step)
    return predicate()
