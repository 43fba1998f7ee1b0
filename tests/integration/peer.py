#!/usr/bin/env python3
"""An independent peer for `ground emu --pty` (issue 3): not the ground session, not the C codec.

Written from protocol/PROTOCOL.md alone (COBS, CRC-16/IBM-3740, the header, HELLO, HELLO_ACK,
PING, PONG, SET_PARAMS, NACK, TELEMETRY), with the standard library only. It starts
`ground emu --pty`, opens the printed path through the kernel as a raw tty, and checks:

  * its own codec against the document's examples (CRC check value, the ACK, ESTOP and HELLO
    wire frames of section 10);
  * a HELLO of a version-1 ground (versions 1..1, header version 1) -> NACK VERSION, field 0xFF
    (section 8.2: this robot speaks version 2 only);
  * HELLO -> HELLO_ACK: version 2, our session id echoed, the emulator's robot id "EMU1",
    the H2 and Kanayama capabilities, a setpoint capacity, <= 10 samples per frame, 100 Hz
    control (the default 10 ms period), an idle telemetry period of 200..500 ms (section 8.1:
    until SET_PARAMS);
  * PING -> PONG: id and ground time echoed, the robot's receive time not after its send time;
  * TELEMETRY: every telemetry_period_ms of robot time, state IDLE, flag SESSION set and
    PARAMS_OK clear, next_index 0 and every slot free;
  * after the ACK of a SET_PARAMS with telemetry 40 ms: TELEMETRY every 40 ms of robot time;
  * a frame with a bad CRC is ignored (no reply; telemetry goes on);
  * SET_PARAMS with mass 0 (below its 0.05 kg minimum) -> NACK OUT_OF_RANGE, field 0;
  * SET_PARAMS with control_period_ms 4 and 51 (outside 5..50) -> NACK OUT_OF_RANGE, field 15;
    with telemetry 20 ms and control 40 ms (telemetry faster than control) -> field 13;
  * SET_PARAMS with control_period_ms 40 -> ACK; a new HELLO -> HELLO_ACK control rate 25 Hz;
  * the emulator stops cleanly (exit 0) on SIGINT.

Usage: peer.py --ground path/to/ground     (exit 0: all checks passed)
"""
import argparse
import os
import random
import select
import signal
import struct
import subprocess
import sys
import termios
import time

# ---- PROTOCOL.md section 4: CRC-16/IBM-3740 --------------------------------------------------


def crc16(data: bytes) -> int:
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if (crc & 0x8000) else (crc << 1)
            crc &= 0xFFFF
    return crc


# ---- section 2: COBS ---------------------------------------------------------------------------


def cobs_encode(body: bytes) -> bytes:
    out = bytearray()
    block = bytearray()
    i = 0
    while i < len(body):
        b = body[i]
        if b == 0:
            out.append(len(block) + 1)
            out += block
            block = bytearray()
        else:
            block.append(b)
            if len(block) == 254:
                out.append(0xFF)
                out += block
                block = bytearray()
                if i + 1 == len(body):
                    return bytes(out)  # canonical: no empty block after a final 0xFF block
        i += 1
    out.append(len(block) + 1)
    out += block
    return bytes(out)


def cobs_decode(enc: bytes):
    out = bytearray()
    i = 0
    while i < len(enc):
        code = enc[i]
        if code == 0 or i + code > len(enc):
            return None  # a block cut short by the end of the frame
        out += enc[i + 1:i + code]
        i += code
        if code < 0xFF and i < len(enc):
            out.append(0)
    return bytes(out)


# ---- section 3: frames -------------------------------------------------------------------------

HELLO, HELLO_ACK, ACK, NACK = 0x01, 0x02, 0x03, 0x04
SET_PARAMS, ESTOP, PING, PONG, TELEMETRY, EVENT = 0x10, 0x23, 0x30, 0x31, 0x40, 0x41


def frame(msg_type: int, seq: int, payload: bytes, version: int = 2) -> bytes:
    body = struct.pack('<BBH', version, msg_type, seq) + payload
    body += struct.pack('<H', crc16(body))
    return cobs_encode(body) + b'\x00'


def parse_body(enc: bytes):
    """(version, type, seq, payload) of a valid frame, else None (section 5's checks)."""
    body = cobs_decode(enc)
    if body is None or len(body) < 6 or len(body) > 174:
        return None
    if struct.unpack('<H', body[-2:])[0] != crc16(body[:-2]):
        return None
    version, msg_type, seq = struct.unpack('<BBH', body[:4])
    return version, msg_type, seq, body[4:-2]


class Fail(Exception):
    pass


def check(cond, what):
    if not cond:
        raise Fail(what)
    print('ok   ' + what)


def self_test():
    check(crc16(b'123456789') == 0x29B1, 'CRC-16/IBM-3740 check value 0x29B1')
    check(crc16(bytes.fromhex('02030200050010')) == 0xE28F, 'CRC of the ACK body example is 0xE28F')
    check(frame(ACK, 2, bytes.fromhex('050010')) == bytes.fromhex('04020302020504108fe200'),
          'ACK example frame (section 10)')
    check(frame(ESTOP, 0x1234, b'') == bytes.fromhex('07022334121c4d00'), 'ESTOP example frame')
    hello = struct.pack('<BBBBI', 2, 2, 0, 1, 0xC0FFEE01)
    check(frame(HELLO, 0, hello) == bytes.fromhex('0302010103020208' '0101eeffc0790800'),
          'HELLO example frame')
    check(cobs_encode(bytes(range(1, 255))) == b'\xff' + bytes(range(1, 255)), 'COBS of 01..FE is FF 01..FE')
    check(cobs_decode(cobs_encode(b'\x00\x00ab\x00')) == b'\x00\x00ab\x00', 'COBS round trip with zeros')


# ---- the link ------------------------------------------------------------------------------------


class Link:
    def __init__(self, path):
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        # Raw 8N1 at 115200 (cfmakeraw by hand), then drop whatever was queued before us.
        a = termios.tcgetattr(self.fd)
        a[0] &= ~(termios.IGNBRK | termios.BRKINT | termios.PARMRK | termios.ISTRIP | termios.INLCR |
                  termios.IGNCR | termios.ICRNL | termios.IXON | termios.IXOFF)
        a[1] &= ~termios.OPOST
        a[2] &= ~(termios.CSIZE | termios.PARENB | termios.CSTOPB)
        a[2] |= termios.CS8 | termios.CREAD | termios.CLOCAL
        a[3] &= ~(termios.ECHO | termios.ECHONL | termios.ICANON | termios.ISIG | termios.IEXTEN)
        a[4] = a[5] = termios.B115200
        a[6][termios.VMIN] = 1
        a[6][termios.VTIME] = 0
        termios.tcsetattr(self.fd, termios.TCSANOW, a)
        termios.tcflush(self.fd, termios.TCIOFLUSH)
        self.buf = bytearray()
        self.seq = 0
        self.bad_frames = 0

    def send(self, msg_type, payload, raw=None, version=2):
        data = raw if raw is not None else frame(msg_type, self.seq, payload, version)
        seq = self.seq
        self.seq = (self.seq + 1) & 0xFFFF
        view = memoryview(data)
        while view:
            _, w, _ = select.select([], [self.fd], [], 1.0)
            if not w:
                raise Fail('port not writable for 1 s')
            n = os.write(self.fd, view)
            view = view[n:]
        return seq

    def frames(self, timeout):
        """Yields (time, version, type, seq, payload) of valid frames until timeout."""
        end = time.monotonic() + timeout
        while True:
            while b'\x00' in self.buf:
                i = self.buf.index(b'\x00')
                enc = bytes(self.buf[:i])
                del self.buf[:i + 1]
                if not enc:
                    continue
                f = parse_body(enc)
                if f is None:
                    self.bad_frames += 1
                    continue
                yield (time.monotonic(),) + f
            left = end - time.monotonic()
            if left <= 0:
                return
            r, _, _ = select.select([self.fd], [], [], left)
            if r:
                self.buf += os.read(self.fd, 4096)

    def wait_for(self, msg_type, timeout, what):
        for f in self.frames(timeout):
            if f[2] == msg_type:
                return f
        raise Fail('no %s within %.1f s' % (what, timeout))


def run(ground):
    self_test()
    emu = subprocess.Popen([ground, 'emu', '--pty', '--quiet'], stdout=subprocess.PIPE,
                           stdin=subprocess.DEVNULL)
    try:
        r, _, _ = select.select([emu.stdout], [], [], 5.0)
        check(bool(r), 'ground emu --pty printed something within 5 s')
        path = emu.stdout.readline().decode().strip()
        check(path.startswith('/dev/pts/'), 'first stdout line is a pty path: ' + path)
        link = Link(path)

        # A version-1 ground's HELLO (header version 1): NACK VERSION (section 8.2).
        old_seq = link.send(HELLO, struct.pack('<BBBBI', 1, 1, 0, 0, 0x0BAD0001), version=1)
        _, _, _, _, nack = link.wait_for(NACK, 2.0, 'NACK of a version-1 HELLO')
        check(struct.unpack('<HBBB', nack) == (old_seq, HELLO, 9, 0xFF),
              'a version-1 HELLO gets NACK VERSION (9), field 0xFF')

        # HELLO -> HELLO_ACK (section 7.1, 7.2)
        session_id = random.Random(7).getrandbits(32)
        link.send(HELLO, struct.pack('<BBBBI', 2, 2, 0, 0, session_id))
        _, version, _, _, ack = link.wait_for(HELLO_ACK, 2.0, 'HELLO_ACK')
        check(len(ack) == 20, 'HELLO_ACK payload is 20 bytes')
        (ver, fw_major, fw_minor, fw_patch, robot_id, sid, caps, capacity, per_frame, rate_hz,
         tel_ms) = struct.unpack('<BBBBIIHHBBH', ack)
        check(version == 2 and ver == 2, 'protocol version 2 chosen, in a version-2 frame')
        check(sid == session_id, 'session id 0x%08x echoed' % session_id)
        check(robot_id == 0x454D5531, 'robot id "EMU1" (0x454d5531), got 0x%08x' % robot_id)
        check(caps & 0x0003 == 0x0003, 'capabilities include H2 and Kanayama+PI (0x%04x)' % caps)
        check(capacity >= 2, 'setpoint capacity %d' % capacity)
        check(1 <= per_frame <= 10, 'max setpoints per frame %d in 1..10' % per_frame)
        check(rate_hz == 100, 'control rate 100 Hz (the default 10 ms period)')
        check(200 <= tel_ms <= 500, 'idle telemetry period %d ms in 200..500' % tel_ms)
        print('     firmware %d.%d.%d' % (fw_major, fw_minor, fw_patch))

        # PING -> PONG (section 7.11, 7.12)
        ping_time = 123456789
        link.send(PING, struct.pack('<II', 77, ping_time))
        t_sent = time.monotonic()
        t_pong, _, _, _, pong = link.wait_for(PONG, 2.0, 'PONG')
        check(len(pong) == 16, 'PONG payload is 16 bytes')
        pid, echoed, robot_rx, robot_tx = struct.unpack('<IIII', pong)
        check(pid == 77 and echoed == ping_time, 'PONG echoes id 77 and the ground time')
        turnaround = (robot_tx - robot_rx) & 0xFFFFFFFF
        check(turnaround < 100000, 'robot turnaround %d us: rx time not after tx time' % turnaround)
        print('     round trip %.1f ms' % ((t_pong - t_sent) * 1e3))

        # TELEMETRY (section 7.14): three in a row, one idle period apart in robot time.
        tms = []
        for f in link.frames(3.0):
            if f[2] == TELEMETRY:
                tms.append(f[4])
                if len(tms) == 3:
                    break
        check(len(tms) == 3, 'three TELEMETRY frames within 3 s')
        check(all(len(p) == 62 for p in tms), 'TELEMETRY payloads are 62 bytes')
        times = [struct.unpack_from('<I', p, 0)[0] for p in tms]
        check(all((b - a) & 0xFFFFFFFF == tel_ms for a, b in zip(times, times[1:])),
              'telemetry every %d ms of robot time: %s' % (tel_ms, times))
        last = tms[-1]
        next_index, free_slots, state, flags, held_mask = struct.unpack_from('<IBBHI', last, 50)
        check(state == 0, 'state IDLE (no parameters yet)')
        check(flags & 0x0100 and not flags & 0x0001, 'flag SESSION set, PARAMS_OK clear (0x%04x)' % flags)
        check(next_index == 0 and free_slots == capacity, 'next_index 0, all %d slots free' % capacity)
        check(held_mask == 0, 'no setpoint held beyond next_index (held_mask 0)')

        # A PING with a broken CRC is not answered.
        bad = bytearray(frame(PING, link.seq, struct.pack('<II', 78, 1)))
        bad[-2] ^= 0x01  # the CRC's high byte, inside the COBS data
        link.send(PING, b'', raw=bytes(bad))
        pongs = [f for f in link.frames(0.3) if f[2] == PONG]
        check(not pongs, 'a PING with a bad CRC gets no PONG')

        # SET_PARAMS with mass 0 kg (min 0.05): NACK OUT_OF_RANGE naming field 0 (section 7.5).
        def set_params(mass, telemetry_ms, control_ms):
            p = struct.pack('<12fIHHH', mass, 0.01, 0.01, 0.08, 0.035, 0.1, 1e-6, 2.0, 0.01, 0.01, 30.0,
                            12.0, 1440, telemetry_ms, 500, control_ms)
            check(len(p) == 58, 'SET_PARAMS payload is 58 bytes')
            return link.send(SET_PARAMS, p)

        def nack_of(seq, field, what):
            _, _, _, _, nack = link.wait_for(NACK, 2.0, 'NACK')
            acked_seq, acked_type, reason, got = struct.unpack('<HBBB', nack)
            check((acked_seq, acked_type, reason, got) == (seq, SET_PARAMS, 2, field),
                  'NACK of SET_PARAMS (%s): OUT_OF_RANGE, field %d (got seq %d type 0x%02x reason %d '
                  'field %d)' % (what, field, acked_seq, acked_type, reason, got))

        nack_of(set_params(0.0, 20, 10), 0, 'mass 0 kg')
        # control_period_ms is field 15, bounds 5..50 ms (section 7.5).
        nack_of(set_params(1.5, 20, 4), 15, 'control period 4 ms')
        nack_of(set_params(1.5, 60, 51), 15, 'control period 51 ms')
        nack_of(set_params(1.5, 20, 40), 13, 'telemetry 20 ms faster than control 40 ms')
        seq = set_params(1.5, 40, 40)
        _, _, _, _, ack = link.wait_for(ACK, 2.0, 'ACK of SET_PARAMS')
        check(struct.unpack('<HB', ack) == (seq, SET_PARAMS), 'SET_PARAMS with control 40 ms ACKed')
        # Its telemetry period (40 ms) from now on (section 7.5), not the idle one.
        tms = []
        for f in link.frames(2.0):
            if f[2] == TELEMETRY:
                tms.append(struct.unpack_from('<I', f[4], 0)[0])
                if len(tms) == 4:
                    break
        check(len(tms) == 4 and all((b - a) & 0xFFFFFFFF == 40 for a, b in zip(tms, tms[1:])),
              'after SET_PARAMS, telemetry every 40 ms of robot time: %s' % tms)
        link.send(HELLO, struct.pack('<BBBBI', 2, 2, 0, 0, session_id ^ 1))
        _, _, _, _, ack = link.wait_for(HELLO_ACK, 2.0, 'HELLO_ACK')
        rate_hz, tel_ms = struct.unpack_from('<BH', ack, 17)
        check((rate_hz, tel_ms) == (25, 40), 'HELLO_ACK reports control 25 Hz, telemetry 40 ms '
              '(got %d Hz, %d ms)' % (rate_hz, tel_ms))
        check(link.bad_frames == 0, 'no bad frame from the robot')
        os.close(link.fd)
    finally:
        if emu.poll() is None:
            emu.send_signal(signal.SIGINT)
            try:
                emu.wait(5.0)
            except subprocess.TimeoutExpired:
                emu.kill()
                emu.wait()
                raise Fail('ground emu ignored SIGINT for 5 s')
    check(emu.returncode == 0, 'ground emu exited 0 on SIGINT')


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--ground', required=True)
    args = ap.parse_args()
    signal.alarm(60)  # nothing here may hang a test run
    try:
        run(args.ground)
    except Fail as e:
        print('FAIL ' + str(e))
        return 1
    print('all checks passed')
    return 0


if __name__ == '__main__':
    sys.exit(main())
