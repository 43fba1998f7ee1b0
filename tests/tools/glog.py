"""Reading ground run logs (protocol/LOGFORMAT.md, formats 1 and 2) in the project's Python tools
(tests/fuzz/make_seeds.py, tests/bench/*.py): the header and every record, as written. A reader
for tools, not a checker: it does not verify CRCs; a record it cannot frame ends the list
(format 1) or is left out (format 2, where each record is its own COBS block).

    import glog                      # after sys.path.insert(0, <repo>/tests/tools)
    log = glog.read("run.glog")      # log.header (dict), log.records [(kind, t_us, payload)]
"""
import json
import struct
from collections import namedtuple

MAGIC = b"GLOG\r\n\x1a\n"
V1_SYNC = 0xA5
KIND_TX, KIND_RX, KIND_NOTE, KIND_TRUTH = 1, 2, 3, 4

Log = namedtuple("Log", "data version header records")


def cobs_decode(block):
    """The bytes a COBS block (without its 0x00 delimiter) encodes; None when it is malformed."""
    out = bytearray()
    i = 0
    while i < len(block):
        code = block[i]
        if code == 0 or i + code > len(block):
            return None
        out += block[i + 1:i + code]
        i += code
        if code < 0xFF and i < len(block):
            out.append(0)
    return bytes(out)


def read(path):
    """The log at `path`: its bytes, format version, header and records (kind, t_us, payload)."""
    data = open(path, "rb").read()
    if data[:8] != MAGIC or len(data) < 16:
        raise SystemExit(f"{path}: not a ground run log")
    (version,) = struct.unpack_from("<H", data, 8)
    (json_len,) = struct.unpack_from("<I", data, 12)
    header = json.loads(data[16:16 + json_len])
    off = 16 + json_len + 4
    records = []
    if version == 1:
        # [0xA5][kind u8][len u16][t_us u64][payload][crc32]
        while off + 12 <= len(data):
            sync, kind, n, t_us = struct.unpack_from("<BBHQ", data, off)
            if sync != V1_SYNC or off + 12 + n + 4 > len(data):
                break
            records.append((kind, t_us, data[off + 12:off + 12 + n]))
            off += 12 + n + 4
    elif version == 2:
        # COBS(kind u8 | len u16 | t_us u64 | payload | crc32) blocks, each ending in 0x00.
        for block in data[off:].split(b"\x00"):
            body = cobs_decode(block) if block else None
            if body is None or len(body) < 15:
                continue
            kind, n, t_us = struct.unpack_from("<BHQ", body, 0)
            records.append((kind, t_us, body[11:11 + n]))
    else:
        raise SystemExit(f"{path}: run log format {version}, this tool reads 1 and 2")
    return Log(data, version, header, records)
