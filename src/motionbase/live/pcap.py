"""Record received UDP datagrams to a pcap file; read UDP datagrams back from pcap and pcapng captures.

- :class:`PcapRecorder` writes classic pcap with nanosecond times (magic ``0xa1b23c4d``, native byte
  order), one record per datagram at its arrival, as ``LINKTYPE_RAW`` (101: IPv4 header + UDP header +
  payload, the real addresses and ports, a valid IPv4 header checksum, UDP checksum 0 = "none") or
  ``link="ethernet"`` (1, zero MACs), so Wireshark's dissectors work. Records are buffered and flushed
  at most every ``flush_ns`` (100 ms) by :meth:`~PcapRecorder.write`, by ``flush()`` and on close, so
  the file is readable as it grows. After opening nothing raises: failures are counted in ``errors``.
- :func:`read_datagrams` / :func:`iter_datagrams` read pcap (us or ns, either byte order, also the
  "modified" pcap) and pcapng (any sections and interfaces, each with its link type, ``if_tsresol``
  and ``if_tsoffset``) of link types Ethernet (1, 802.1Q tags too), raw IP (101, and 12, the old
  DLT_RAW; 228 IPv4, 229 IPv6), Linux cooked SLL (113) and SLL2 (276), BSD null (0), OpenBSD loop
  (108): the IPv4 and IPv6 UDP datagrams, times as exact integer ns. The other records (ARP, TCP, IP
  fragments, records cut short) are counted by reason in the ``skipped`` Counter given.

dpkt (the field's packet library) builds the IPv4/UDP headers, writes the file (``dpkt.pcap.Writer``,
given exact ``Decimal`` seconds), parses every file and record header and pcapng block, and decodes
the link and network layers. By hand, since dpkt's readers cannot be used: the loops over records
and blocks. ``dpkt.pcap.Reader`` yields float seconds (a microsecond file's times come back rounded)
and passes a cut-short last record off as whole; ``dpkt.pcapng.Reader`` divides by a float, applies
the first interface's link type and resolution to every packet and raises on a cut-short block. So
here: the integer time arithmetic, the interface table, the two option values, the UDP length check.
"""

from __future__ import annotations

import contextlib
import socket
import struct
import time
from collections import Counter
from collections.abc import Iterator
from decimal import Decimal
from os import PathLike
from typing import BinaryIO, NamedTuple

import dpkt

__all__ = ["Datagram", "PcapError", "PcapRecorder", "iter_datagrams", "read_datagrams"]

Address = tuple[str, int]
_WRITE_LINKS = {"ip": 101, "ethernet": 1}  # LINKTYPE_RAW is 101 in files (dpkt.pcap.DLT_RAW is 12 on Linux)
_MAX_NS = (1 << 32) * 10**9  # pcap's seconds are 32-bit unsigned
_MAX_RECORD = 1 << 26  # a larger length field is corruption (and must not become one huge read)
_PCAP = dpkt.pcap
_NG = dpkt.pcapng
_BLOCKS = {_NG.PCAPNG_BT_EPB: (_NG.EnhancedPacketBlock, _NG.EnhancedPacketBlockLE),
           _NG.PCAPNG_BT_PB: (_NG.PacketBlock, _NG.PacketBlockLE)}


class PcapError(ValueError):
    """A capture that cannot be opened, written or read; the message names the file."""


class Datagram(NamedTuple):
    t_ns: int  # arrival, nanoseconds since the Unix epoch
    src: Address
    dst: Address
    payload: bytes


class PcapRecorder:
    """Appends every datagram given to :meth:`write` to a new pcap file at ``path``."""

    def __init__(self, path: str | PathLike[str], link: str = "ip", flush_ns: int = 100_000_000) -> None:
        if link not in _WRITE_LINKS:
            raise PcapError(f"{path}: link {link!r} is not one of {', '.join(_WRITE_LINKS)}")
        self.path, self.link, self.flush_ns = path, link, flush_ns
        self.written = 0  # records in the file (once flushed)
        self.errors = 0  # datagrams not recorded: bad addresses or times, and the write that failed
        self.error: str | None = None  # why writing stopped
        file = None
        try:
            file = open(path, "wb", buffering=1 << 16)
            self._writer = _PCAP.Writer(file, snaplen=65535, linktype=_WRITE_LINKS[link], nano=True)
            file.flush()  # the header: readable at once
        except OSError as exc:
            if file is not None:
                with contextlib.suppress(OSError):
                    file.close()
            raise PcapError(f"{path}: cannot write a pcap file ({exc.strerror or exc})") from None
        self._file: BinaryIO | None = file
        self._flushed = time.monotonic_ns()

    def write(self, payload: bytes, t_ns: int, src: Address, dst: Address) -> None:
        """Record one datagram that arrived at ``t_ns`` (ns since the epoch) from ``src`` at ``dst``."""
        if self._file is None:
            return
        try:
            if not 0 <= t_ns < _MAX_NS:
                raise ValueError(t_ns)
            udp = dpkt.udp.UDP(sport=src[1], dport=dst[1], ulen=8 + len(payload))
            frame = bytes(dpkt.ip.IP(src=socket.inet_aton(src[0]), dst=socket.inet_aton(dst[0]), p=17,
                                     ttl=64, id=self.written & 0xFFFF, data=udp.pack_hdr() + payload))
            if self.link == "ethernet":
                frame = bytes(dpkt.ethernet.Ethernet(src=bytes(6), dst=bytes(6), data=frame))
        except Exception:  # a bad address, port, size or time: that datagram is lost, not the loop
            self.errors += 1
            return
        try:
            self._writer.writepkt_time(frame, Decimal(t_ns).scaleb(-9))  # exact: dpkt takes any number
            self.written += 1
            now = time.monotonic_ns()
            if now - self._flushed >= self.flush_ns:
                self._flushed = now
                self._file.flush()
        except OSError as exc:
            self._stop(exc)

    def flush(self) -> None:
        """Push the buffered records to the file now (e.g. on an idle tick)."""
        if self._file is not None:
            try:
                self._file.flush()
                self._flushed = time.monotonic_ns()
            except OSError as exc:
                self._stop(exc)

    def flush_due(self) -> None:
        """:meth:`flush` when the last flush is ``flush_ns`` old (cheap: for every idle tick)."""
        if self._file is not None and time.monotonic_ns() - self._flushed >= self.flush_ns:
            self.flush()

    def _stop(self, exc: OSError) -> None:
        self.errors += 1
        self.error = f"{self.path}: {exc.strerror or exc}; recording stopped"
        self.close()

    def close(self) -> None:
        file, self._file = self._file, None
        if file is not None:
            try:
                file.close()
            except OSError as exc:
                if self.error is None:  # not already counted by _stop
                    self.errors += 1
                    self.error = f"{self.path}: {exc.strerror or exc}"

    def __enter__(self) -> PcapRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _raw_ip(frame: bytes) -> object:
    version = frame[0] >> 4 if frame else 0
    return dpkt.ip.IP(frame) if version == 4 else dpkt.ip6.IP6(frame) if version == 6 else frame


_LINKS = {  # link type -> the frame's network layer, decoded by dpkt
    0: lambda b: dpkt.loopback.Loopback(b).data, 108: lambda b: dpkt.loopback.Loopback(b).data,
    1: lambda b: dpkt.ethernet.Ethernet(b).data, 12: _raw_ip, 101: _raw_ip,
    228: dpkt.ip.IP, 229: dpkt.ip6.IP6,
    113: lambda b: dpkt.sll.SLL(b).data, 276: lambda b: dpkt.sll2.SLL2(b).data,
}


def _check_link(path: object, linktype: int) -> int:
    if linktype not in _LINKS:
        raise PcapError(f"{path}: link type {linktype} is not supported (only {sorted(_LINKS)})")
    return linktype


def _udp(net: object) -> tuple[Address, Address, bytes] | str:
    """The datagram in a decoded network layer, or why there is none."""
    if isinstance(net, dpkt.ip.IP):
        if net.mf or net.offset:
            return "ip fragment"
        family = socket.AF_INET
    elif isinstance(net, dpkt.ip6.IP6):
        if 44 in net.extension_hdrs:
            return "ip fragment"
        family = socket.AF_INET6
    else:
        return "not ip"
    udp = net.data
    if net.p != 17:
        return "not udp"
    if not isinstance(udp, dpkt.udp.UDP) or not 0 <= udp.ulen - 8 <= len(udp.data):
        return "truncated"
    return ((socket.inet_ntop(family, net.src), udp.sport), (socket.inet_ntop(family, net.dst), udp.dport),
            bytes(udp.data[: udp.ulen - 8]))


def _pcap(f: BinaryIO, header: type, linktype: int, ns: int, skipped: Counter[str]) -> Iterator[tuple]:
    size = header.__hdr_len__
    while raw := f.read(size):
        if len(raw) < size:
            break
        record = header(raw)
        if record.caplen > _MAX_RECORD:
            skipped["malformed"] += 1
            return
        data = f.read(record.caplen)
        if len(data) < record.caplen:
            break
        yield linktype, record.tv_sec * 10**9 + record.tv_usec * ns, data
    else:
        return
    skipped["truncated"] += 1  # the last record, cut short (e.g. still being written)


def _pcapng(f: BinaryIO, path: object, skipped: Counter[str]) -> Iterator[tuple]:
    order, interfaces = "<", []  # per interface: (link type, time units per second, offset in ns)
    while head := f.read(8):
        if len(head) < 8:
            break
        kind = struct.unpack(order + "I", head[:4])[0]
        if kind == _NG.PCAPNG_BT_SHB:  # a new section: its own byte order and interfaces
            head += f.read(4)
            order, interfaces = ("<" if head[8:12] == b"\x4d\x3c\x2b\x1a" else ">"), []
        length = struct.unpack(order + "I", head[4:8])[0]
        if not len(head) + 4 <= length <= _MAX_RECORD:
            skipped["malformed"] += 1
            return
        body = f.read(length - len(head))
        if len(body) < length - len(head):
            break
        le, block = order == "<", head + body
        try:
            if kind == _NG.PCAPNG_BT_IDB:
                idb = (_NG.InterfaceDescriptionBlockLE if le else _NG.InterfaceDescriptionBlock)(block)
                per_s, offset = 10**6, 0
                for opt in idb.opts:
                    if opt.code == _NG.PCAPNG_OPT_IF_TSRESOL and opt.data:
                        per_s = (2 if opt.data[0] & 0x80 else 10) ** (opt.data[0] & 0x7F)
                    elif opt.code == _NG.PCAPNG_OPT_IF_TSOFFSET and len(opt.data) >= 8:
                        offset = struct.unpack(order + "q", opt.data[:8])[0] * 10**9
                interfaces.append((_check_link(path, idb.linktype), per_s, offset))
            elif kind in _BLOCKS:
                packet = _BLOCKS[kind][le](block)
                linktype, per_s, offset = interfaces[packet.iface_id]
                ticks = packet.ts_high << 32 | packet.ts_low
                yield linktype, ticks * 10**9 // per_s + offset, packet.pkt_data
            elif kind == _NG.PCAPNG_BT_SPB:
                skipped["no time stamp"] += 1
        except (dpkt.UnpackError, IndexError, struct.error):
            skipped["malformed"] += 1
    else:
        return
    skipped["truncated"] += 1


def iter_datagrams(path: str | PathLike[str], skipped: Counter[str] | None = None) -> Iterator[Datagram]:
    """The UDP datagrams of a pcap or pcapng file, in file order; the records that are not one are
    counted in ``skipped`` by reason. The file's header is checked before this returns."""
    skipped = Counter() if skipped is None else skipped
    try:
        f = open(path, "rb")
    except OSError as exc:
        raise PcapError(f"{path}: cannot read ({exc.strerror or exc})") from None
    try:
        head = f.read(24)
        magic = int.from_bytes(head[:4], "big")
        ng = magic == _NG.PCAPNG_BT_SHB
        if not head:
            raise PcapError(f"{path}: empty, not a pcap or pcapng file")
        if not ng and magic not in _PCAP.MAGIC_TO_PKT_HDR:
            raise PcapError(f"{path}: not a pcap or pcapng file (magic 0x{head[:4].hex()})")
        if len(head) < (12 if ng else 24):
            raise PcapError(f"{path}: too short for a {'pcapng' if ng else 'pcap'} file")
        if ng:
            if head[8:12] not in (b"\x4d\x3c\x2b\x1a", b"\x1a\x2b\x3c\x4d"):
                raise PcapError(f"{path}: pcapng with an unknown byte-order magic 0x{head[8:12].hex()}")
            f.seek(0)
            records = _pcapng(f, path, skipped)
        else:
            le = magic in (_PCAP.PMUDPCT_MAGIC, _PCAP.PMUDPCT_MAGIC_NANO, _PCAP.PACPDOM_MAGIC)
            linktype = _check_link(path, (_PCAP.LEFileHdr if le else _PCAP.FileHdr)(head).linktype & 0xFFFF)
            ns = 1 if magic in (_PCAP.TCPDUMP_MAGIC_NANO, _PCAP.PMUDPCT_MAGIC_NANO) else 1000
            records = _pcap(f, _PCAP.MAGIC_TO_PKT_HDR[magic], linktype, ns, skipped)
    except BaseException:
        f.close()
        raise
    return _datagrams(f, records, skipped)


def _datagrams(f: BinaryIO, records: Iterator[tuple], skipped: Counter[str]) -> Iterator[Datagram]:
    with f:
        try:
            for linktype, t_ns, frame in records:
                try:
                    got = _udp(_LINKS[linktype](frame))
                except (dpkt.UnpackError, struct.error, ValueError, IndexError):
                    got = "malformed"
                if isinstance(got, str):
                    skipped[got] += 1
                else:
                    yield Datagram(t_ns, *got)
        except OSError as exc:
            raise PcapError(f"{f.name}: cannot read ({exc.strerror or exc})") from None


def read_datagrams(path: str | PathLike[str], skipped: Counter[str] | None = None) -> list[Datagram]:
    """All the UDP datagrams of a pcap or pcapng file (see :func:`iter_datagrams`)."""
    return list(iter_datagrams(path, skipped))
