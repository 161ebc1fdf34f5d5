"""Atomic text/table writing."""

import os
import stat

from motionbase.tables import write_table, write_text_atomic


def test_written_files_get_the_usual_mode_not_mkstemps_0600(tmp_path):
    mask = os.umask(0o022)
    try:
        write_text_atomic(tmp_path / "a.txt", "x")
        write_table(tmp_path / "b.csv", {"t": [0.0, 1.0]})
    finally:
        os.umask(mask)
    for name in ("a.txt", "b.csv"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644
    assert (tmp_path / "b.csv").read_text() == "t\n0.0\n1.0\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.csv"]  # no temporary left
