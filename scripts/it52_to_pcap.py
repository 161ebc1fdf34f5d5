"""Turn the IT52-NHLSF1 F1 24 recordings (github.com/DavidHlavacek/IT52-NHLSF1, ``recordings/*.bin``; no
licence, so not shipped) into the pcap captures ``MOTIONBASE_RECORDINGS`` names a folder of.

Run: python scripts/it52_to_pcap.py BIN_FOLDER PCAP_FOLDER, then
MOTIONBASE_RECORDINGS=PCAP_FOLDER python -m pytest tests/test_recordings.py tests/test_telemetry_check.py

The .bin format (that repository's ``recordings/README.md``): u32 count, then per packet
``<f32 recorder time, s><u32 length><the UDP payload>``. Each payload is written as it is, as raw IPv4/UDP
to port 20777 (F1's), with the recorder's time, by dpkt's writer (not motionbase's recorder, so the tests
read a capture their own code did not write).
"""

from __future__ import annotations

import socket
import struct
import sys
from pathlib import Path

import dpkt


def convert(src: Path, dst: Path) -> None:
    dst.mkdir(parents=True, exist_ok=True)
    for p in sorted(src.glob("*.bin")):
        b = p.read_bytes()
        n = struct.unpack_from("<I", b)[0]
        off, packets = 4, []
        for _ in range(n):
            t, size = struct.unpack_from("<fI", b, off)
            off += 8
            packets.append((t, b[off:off + size]))
            off += size
        if off != len(b):
            raise SystemExit(f"{p}: {len(b) - off} bytes after the {n} packets its header counts")
        with open(dst / (p.stem + ".pcap"), "wb") as fh:
            w = dpkt.pcap.Writer(fh, linktype=dpkt.pcap.DLT_RAW, nano=True)
            for t, data in packets:
                u = dpkt.udp.UDP(sport=50000, dport=20777, data=data)
                u.ulen = 8 + len(data)
                here = socket.inet_aton("127.0.0.1")
                ip = dpkt.ip.IP(src=here, dst=here, p=17, data=u)
                ip.len = 20 + len(u)
                w.writepkt(bytes(ip), ts=1.7e9 + t)
        print(f"{p.name}: {n} datagrams")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print("usage: python scripts/it52_to_pcap.py BIN_FOLDER PCAP_FOLDER", file=sys.stderr)
        raise SystemExit(2)
    convert(Path(sys.argv[1]), Path(sys.argv[2]))
