"""motionbase.live.pcap against scapy, a pcap implementation of its own: what the recorder writes is
read by scapy (times, addresses, ports, payloads, IPv4 checksum), what scapy writes is read by
read_datagrams (every link type, both byte orders, microseconds and nanoseconds, pcapng)."""

import os
import re
import struct
from collections import Counter
from decimal import Decimal

import pytest

dpkt = pytest.importorskip("dpkt")
pytest.importorskip("scapy")

from scapy.layers.inet import ICMP, IP, TCP, UDP, fragment  # noqa: E402
from scapy.layers.inet6 import IPv6  # noqa: E402
from scapy.layers.l2 import ARP, CookedLinux, CookedLinuxV2, Dot1Q, Ether, Loopback, LoopbackOpenBSD  # noqa: E402
from scapy.utils import PcapNgWriter, PcapWriter, RawPcapNgReader, RawPcapReader, rdpcap  # noqa: E402

from motionbase.live.pcap import Datagram, PcapError, PcapRecorder, iter_datagrams, read_datagrams  # noqa: E402

T0 = 1_754_000_000  # s since the epoch: a float of T0 + ns / 1e9 cannot hold the nanoseconds
SENT = [  # payload, t_ns, src, dst
    (b"hello", T0 * 10**9 + 123_456_789, ("192.168.1.20", 5555), ("127.0.0.1", 4444)),
    (b"", T0 * 10**9 + 123_456_790, ("10.0.0.1", 1), ("10.0.0.2", 65535)),
    (bytes(range(256)) * 6, (T0 + 1) * 10**9 + 999_999_999, ("127.0.0.1", 49152), ("127.0.0.1", 5606)),
]


@pytest.mark.parametrize("link, linktype", [("ip", 101), ("ethernet", 1)])
def test_recorder_file_is_read_by_scapy(tmp_path, link, linktype):
    path = tmp_path / "rec.pcap"
    with PcapRecorder(path, link=link) as rec:
        for sent in SENT:
            rec.write(*sent)
    assert (rec.written, rec.errors) == (3, 0)
    assert struct.unpack("=I", path.read_bytes()[:4])[0] == 0xA1B23C4D  # nanosecond pcap
    with RawPcapReader(str(path)) as reader:
        assert reader.nano and reader.linktype == linktype
        metadata = [meta for _, meta in reader]
    for (payload, t_ns, src, dst), meta, packet in zip(SENT, metadata, rdpcap(str(path)), strict=True):
        assert meta.sec * 10**9 + meta.usec == t_ns
        ip, udp = packet[IP], packet[UDP]
        assert ((ip.src, udp.sport), (ip.dst, udp.dport)) == (src, dst)
        assert bytes(udp.payload) == payload and (ip.len, udp.len) == (28 + len(payload), 8 + len(payload))
        check = ip.copy()
        del check.chksum  # scapy computes it anew
        assert IP(bytes(check)).chksum == ip.chksum
    assert read_datagrams(path) == [Datagram(t, s, d, p) for p, t, s, d in SENT]


def test_recorder_file_is_readable_while_written(tmp_path):
    path = tmp_path / "live.pcap"
    with PcapRecorder(path, flush_ns=10**12) as rec:  # no flush due: the record waits in the buffer
        assert read_datagrams(path) == []  # but the header is there at once
        rec.write(*SENT[0])
        assert path.stat().st_size == 24
        rec.flush()
        assert len(rdpcap(str(path))) == 1
    path = tmp_path / "each.pcap"
    with PcapRecorder(path, flush_ns=0) as rec:  # a flush due at every write
        for i, sent in enumerate(SENT):
            rec.write(*sent)
            assert len(rdpcap(str(path))) == i + 1


def test_recorder_counts_errors_and_never_raises_after_opening(tmp_path):
    with pytest.raises(PcapError, match=re.escape(str(tmp_path / "none"))):
        PcapRecorder(tmp_path / "none" / "x.pcap")
    with pytest.raises(PcapError, match="link 'wifi'"):
        PcapRecorder(tmp_path / "x.pcap", link="wifi")
    path = tmp_path / "x.pcap"
    rec = PcapRecorder(path, flush_ns=0)
    payload, t_ns, src, dst = SENT[0]
    rec.write(payload, t_ns, ("localhost", 1), dst)  # a name, not an address
    rec.write(payload, -1, src, dst)
    rec.write(payload, t_ns, ("127.0.0.1", 70000), dst)
    rec.write(bytes(65600), t_ns, src, dst)  # larger than an IPv4 packet
    assert (rec.written, rec.errors) == (0, 4)
    rec.write(*SENT[0])
    assert (rec.written, rec.errors) == (1, 4)
    if os.path.exists("/dev/full"):  # the disk fills up: ENOSPC at the next flush
        with pytest.raises(PcapError, match="/dev/full: cannot write a pcap file"):
            PcapRecorder("/dev/full")  # the header cannot be flushed: an opening error
        full = os.open("/dev/full", os.O_WRONLY)
        os.dup2(full, rec._file.fileno())
        os.close(full)
        rec.write(*SENT[1])
        assert rec.errors == 5 and "recording stopped" in rec.error
        rec.write(*SENT[2])
    rec.close()
    rec.close()
    assert rec.errors == (5 if os.path.exists("/dev/full") else 4)
    assert [d.payload for d in read_datagrams(path)] == [b"hello"]


def _ip4(i):
    return IP(src=f"10.0.{i}.1", dst="127.0.0.1") / UDP(sport=40000 + i, dport=5606) / (b"dgram%d" % i)


def _ip6(i):
    return IPv6(src=f"fd00::{i + 1}", dst="::1") / UDP(sport=40000 + i, dport=5606) / (b"dgram%d" % i)


LINKS = {  # name: (frame, link type, nanoseconds, byte order)
    "ethernet": (lambda i: Ether() / _ip4(i), 1, False, "<"),
    "ethernet-be-ns": (lambda i: Ether() / _ip4(i), 1, True, ">"),
    "ethernet-ns": (lambda i: Ether() / _ip4(i), 1, True, "<"),
    "ethernet-be": (lambda i: Ether() / _ip4(i), 1, False, ">"),
    "vlan": (lambda i: Ether() / Dot1Q(vlan=7) / _ip4(i), 1, False, "<"),
    "ethernet-ipv6": (lambda i: Ether() / _ip6(i), 1, True, "<"),
    "raw": (_ip4, 101, True, "<"),
    "raw-ipv6": (_ip6, 101, False, ">"),
    "raw-dlt12": (_ip4, 12, False, "<"),
    "ipv4": (_ip4, 228, False, "<"),
    "ipv6": (_ip6, 229, False, "<"),
    "sll": (lambda i: CookedLinux() / _ip4(i), 113, False, "<"),
    "sll2": (lambda i: CookedLinuxV2() / _ip4(i), 276, True, ">"),
    "null": (lambda i: Loopback() / _ip4(i), 0, False, "<"),
    "null-ipv6": (lambda i: Loopback(type=30) / _ip6(i), 0, False, "<"),
    "openbsd-loop": (lambda i: LoopbackOpenBSD() / _ip4(i), 108, True, "<"),
}


@pytest.mark.parametrize("name", LINKS)
def test_reads_the_pcaps_scapy_writes(tmp_path, name):
    frame, linktype, nano, order = LINKS[name]
    path = tmp_path / f"{name}.pcap"
    with PcapWriter(str(path), linktype=linktype, nano=nano, endianness=order) as writer:
        writer.write_header(frame(0))  # write_packet() alone writes none; linktype=0 counts as unset
        for i in range(3):
            writer.write_packet(frame(i), sec=T0 + i, usec=(123_456_789 if nano else 123_456) + i)
    assert path.read_bytes()[:4] == struct.pack(order + "I", 0xA1B23C4D if nano else 0xA1B2C3D4)
    six = "ipv6" in name
    assert read_datagrams(path) == [
        Datagram((T0 + i) * 10**9 + (123_456_789 + i if nano else (123_456 + i) * 1000),
                 (f"fd00::{i + 1}" if six else f"10.0.{i}.1", 40000 + i),
                 ("::1" if six else "127.0.0.1", 5606), b"dgram%d" % i)
        for i in range(3)
    ]


def test_reads_a_pcapng_scapy_writes_with_interfaces_of_other_link_types(tmp_path):
    path = tmp_path / "capture.pcapng"
    frames = [Ether() / _ip4(0), CookedLinux() / _ip4(1), Ether() / _ip4(2), LoopbackOpenBSD() / _ip4(3)]
    for frame, interface in zip(frames, ["eth0", "any", "eth0", "lo0"], strict=True):
        frame.sniffed_on = interface  # scapy writes one interface block per name, with its link type
    with PcapNgWriter(str(path)) as writer:
        writer.write_header(frames[0])
        for i, frame in enumerate(frames):
            writer.write_packet(frame, sec=Decimal(T0 + i) + Decimal("0.654321"))
    with RawPcapNgReader(str(path)) as reader:
        assert [meta.linktype for _, meta in reader] == [1, 113, 1, 108]
    got = read_datagrams(path)
    assert [(d.t_ns, d.src, d.payload) for d in got] == [
        ((T0 + i) * 10**9 + 654_321_000, (f"10.0.{i}.1", 40000 + i), b"dgram%d" % i) for i in range(4)
    ]


def test_pcapng_time_resolution_and_offset_agree_with_scapy(tmp_path):
    """dpkt writes the blocks (scapy's writer has no if_tsresol); scapy's reader is the reference."""
    ng = dpkt.pcapng

    def interface(linktype, *options):
        opts = [ng.PcapngOptionLE(code=code, data=data) for code, data in options]
        return ng.InterfaceDescriptionBlockLE(linktype=linktype, opts=[*opts, ng.PcapngOptionLE(code=0)])

    idbs = [interface(1, (ng.PCAPNG_OPT_IF_TSRESOL, b"\x09")),  # ns
            interface(101, (ng.PCAPNG_OPT_IF_TSRESOL, b"\x8a")),  # 1/1024 s
            interface(113)]  # default: us
    ticks = [(0, T0 * 10**9 + 987_654_321), (1, T0 * 1024 + 512), (2, T0 * 10**6 + 5)]
    path = tmp_path / "resolution.pcapng"
    with open(path, "wb") as f:
        writer = ng.Writer(f, idb=idbs)
        for i, (iface, tick) in enumerate(ticks):
            frame = [Ether() / _ip4(i), _ip4(i), CookedLinux() / _ip4(i)][iface]
            writer.writepkt(ng.EnhancedPacketBlockLE(
                iface_id=iface, ts_high=tick >> 32, ts_low=tick & 0xFFFFFFFF, pkt_data=bytes(frame)))
    with RawPcapNgReader(str(path)) as reader:
        expected = [(meta.tshigh << 32 | meta.tslow) * 10**9 // meta.tsresol for _, meta in reader]
    assert expected == [T0 * 10**9 + 987_654_321, T0 * 10**9 + 500_000_000, T0 * 10**9 + 5_000]
    assert [d.t_ns for d in read_datagrams(path)] == expected
    path.write_bytes(path.read_bytes().replace(bytes(idbs[2]), bytes(interface(  # +10 s on the third
        113, (ng.PCAPNG_OPT_IF_TSOFFSET, struct.pack("<q", 10))))))
    assert read_datagrams(path)[2].t_ns == expected[2] + 10 * 10**9


def test_only_udp_is_returned_and_the_rest_counted(tmp_path):
    path = tmp_path / "mixed.pcap"
    big = IP(src="10.0.0.9", dst="10.0.0.2") / UDP(sport=9, dport=9) / (b"x" * 2500)
    cut = bytes(Ether() / _ip4(5))[:-3]  # cut short by the snap length: the record is whole, the UDP not
    with PcapWriter(str(path), linktype=1) as writer:
        writer.write_header(None)
        for frame in [Ether() / ARP(), Ether() / _ip4(0), Ether() / IP() / TCP(), Ether() / IP() / ICMP(),
                      *(Ether() / f for f in fragment(big, fragsize=1000)),
                      Ether() / IPv6() / TCP(), Ether() / _ip6(1)]:
            writer.write_packet(frame, sec=T0, usec=1)
        writer.write_packet(cut, sec=T0, usec=2, wirelen=len(cut) + 3)
    skipped = Counter()
    got = read_datagrams(path, skipped)
    assert [(d.src, d.payload) for d in got] == [(("10.0.0.1", 40000), b"dgram0"),
                                                 (("fd00::2", 40001), b"dgram1")]
    assert skipped == {"not ip": 1, "not udp": 3, "ip fragment": 3, "truncated": 1}


@pytest.mark.parametrize("kind, cut", [("pcap", 5), ("pcap", 30), ("pcapng", 5)])
def test_a_cut_short_last_record_is_counted(tmp_path, kind, cut):
    path = tmp_path / f"cut.{kind}"
    with (PcapWriter(str(path), linktype=1) if kind == "pcap" else PcapNgWriter(str(path))) as writer:
        writer.write_header(Ether())
        for i in range(3):
            writer.write_packet(Ether() / _ip4(i), sec=T0 + i)
    path.write_bytes(path.read_bytes()[:-cut])  # pcap: into the data (5) or into the record header (30)
    skipped = Counter()
    assert [d.payload for d in iter_datagrams(path, skipped)] == [b"dgram0", b"dgram1"]
    assert skipped == {"truncated": 1}


def test_errors_name_the_file_and_why(tmp_path):
    cases = {"missing.pcap": (None, "cannot read"),
             "empty.pcap": (b"", "empty, not a pcap or pcapng file"),
             "notes.txt": (b"hello, this is text\n", "not a pcap or pcapng file (magic 0x68656c6c)"),
             "short.pcap": (bytes.fromhex("d4c3b2a1020004"), "too short for a pcap file")}
    for name, (content, why) in cases.items():
        if content is not None:
            (tmp_path / name).write_bytes(content)
        with pytest.raises(PcapError, match=re.escape(f"{tmp_path / name}: {why}")):
            read_datagrams(tmp_path / name)
    path = tmp_path / "wifi.pcap"
    with PcapWriter(str(path), linktype=105) as writer:  # IEEE 802.11
        writer.write_header(None)
        writer.write_packet(b"\x00" * 24, sec=T0)
    with pytest.raises(PcapError, match=re.escape(f"{path}: link type 105 is not supported")):
        iter_datagrams(path)  # at once, not at the first record
