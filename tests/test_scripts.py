"""Every script in scripts/ runs and prints what its docstring promises (scripts/benchmark.py: in
tests/test_bench.py, whose one short benchmark is that script's run)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motionbase import Parameters, manoeuvre, noc
from motionbase.trajectory import MANOEUVRES

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def run(name, *args, cwd=None):
    res = subprocess.run([sys.executable, str(SCRIPTS / name), *map(str, args)], capture_output=True,
                         text=True, timeout=600, cwd=cwd)
    assert res.returncode == 0, res.stderr
    return res.stdout


def test_leg_forces_script():
    out = run("leg_forces.py")
    assert "t = 0.00 s" in out and "largest |NOC - Pinocchio|" in out


def test_compare_script():
    out = run("compare.py")
    assert out.count("max diff") == 8  # four manoeuvres, with and without leg masses


def test_paper_figures_script(tmp_path):
    run("paper_figures.py", tmp_path / "paper")
    assert (tmp_path / "paper" / "report.md").exists()
    assert len(list((tmp_path / "paper").glob("fig*.png"))) == 6


def test_design_sweep_script_peaks_match_the_papers_route():
    out = run("design_sweep.py", 3).splitlines()
    row = out[2].split()  # r*_z = 0: peaks for base sides 1.6, 2.0, 2.4
    assert float(row[0]) == 0.0
    motions = [manoeuvre(name, samples=301) for name in MANOEUVRES]
    for side, shown in zip((1.6, 2.0, 2.4), row[1:], strict=True):
        params = Parameters(base_side=side, platform_com=[0.0, 0.3, 0.0])
        peak = max(np.abs(noc.leg_forces(params, m)).max() for m in motions)  # the paper's route
        assert float(shown) == pytest.approx(peak / 1e3, abs=0.006)


def test_identify_payload_script_meets_the_targets():
    import re

    out = run("identify_payload.py")
    mass = float(re.search(r"identified [\d.]+ kg \(([-+\d.]+) %\)", out).group(1))
    com = float(re.search(r"centre of mass error: ([\d.]+) mm", out).group(1))
    pred = float(re.search(r"identified vs truth: max ([\d.]+) %", out).group(1))
    assert abs(mass) < 0.5 and com < 5.0 and pred < 1.0  # the targets


@pytest.mark.realtime
def test_jsbsim_live_script_streams_fgnetfdm_at_real_time():
    import socket
    import time

    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(10)
    proc = subprocess.Popen([sys.executable, str(SCRIPTS / "jsbsim_live.py"), "c1723", "--port",
                             str(rx.getsockname()[1]), "--duration", "3"], stdout=subprocess.PIPE, text=True)
    sizes, times = [], []
    try:
        while True:
            sizes.append(len(rx.recv(4096)))
            times.append(time.perf_counter())
            rx.settimeout(2)
    except TimeoutError:
        pass
    proc.wait(30)
    rx.close()
    assert proc.returncode == 0 and set(sizes) == {408}
    assert 2.5 < times[-1] - times[0] < 3.5 and 150 < len(sizes) < 200  # 60 Hz, paced at real time


def test_it52_to_pcap_writes_what_a_pcap_reader_reads(tmp_path):
    """A .bin in the IT52-NHLSF1 format (made here: two payloads) becomes a pcap that scapy reads back,
    payloads and port as written; a truncated file is refused."""
    import struct

    from scapy.all import UDP, rdpcap

    src, dst = tmp_path / "bin", tmp_path / "pcap"
    src.mkdir()
    payloads = [b"\x01\x02\x03", bytes(range(40))]
    body = struct.pack("<I", len(payloads)) + b"".join(struct.pack("<fI", 0.5 * k, len(p)) + p
                                                         for k, p in enumerate(payloads))
    (src / "lap.bin").write_bytes(body)
    run("it52_to_pcap.py", src, dst)
    got = rdpcap(str(dst / "lap.pcap"))
    assert [bytes(pkt[UDP].payload) for pkt in got] == payloads
    assert all(pkt[UDP].dport == 20777 for pkt in got)
    (src / "lap.bin").write_bytes(body[:-3])
    res = subprocess.run([sys.executable, str(SCRIPTS / "it52_to_pcap.py"), str(src), str(dst)],
                         capture_output=True, text=True)
    assert res.returncode != 0
