#!/usr/bin/env bash
# The whole test suite on a fresh machine, exactly as CI runs it (.ci/run calls this script):
# Chromium for the browser tests from Debian when missing (needs root; without root, install
# chromium and chromium-driver yourself or set MOTIONBASE_SKIP_BROWSER=1 to skip those tests),
# a fresh virtual environment .venv with the test and docs extras (installed by uv), ruff, the docs site built
# strictly, then pytest (in parallel on every core, then the wall-clock tests alone).
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1; then
    if [ -n "${MOTIONBASE_SKIP_BROWSER:-}" ]; then
        echo "test.sh: no chromium/chromedriver; MOTIONBASE_SKIP_BROWSER is set, the browser tests skip"
    elif [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        echo "test.sh: installing chromium and chromium-driver from Debian (log: /tmp/motionbase-apt.log)"
        (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver) \
            >/tmp/motionbase-apt.log 2>&1 || { echo "test.sh: apt-get failed, see /tmp/motionbase-apt.log" >&2; exit 1; }
    else
        echo "test.sh: the browser tests need chromium and chromium-driver: install them (as root:" \
             "apt-get install chromium chromium-driver) or set MOTIONBASE_SKIP_BROWSER=1" >&2
        exit 1
    fi
fi
# every Python process of the suite (xdist workers, the live driver and its children, CLI subprocesses,
# Dask workers) imports NumPy, SciPy, numba and the package: with PYTHONDONTWRITEBYTECODE set (some
# hosts and containers set it) none of that is ever cached as bytecode and each process compiles it
# again (import motionbase.cli 2.4 s against 0.75 s, the live log writer's start 7.4 s against 3.0 s on
# the 2-core host of 2026-12-22); this .venv is the script's own, so its bytecode is written
unset PYTHONDONTWRITEBYTECODE
python3 -m venv .venv
. .venv/bin/activate
# uv resolves and installs the same packages from PyPI as pip, in a quarter of the time (cold caches:
# 27 s against 124 s on the 2-core host of 2026-12-22)
python -m pip install -q --upgrade pip uv
python -m uv pip install -q -e ".[test,docs]"
ruff check src tests scripts
NO_MKDOCS_2_WARNING=1 mkdocs build --strict --quiet --site-dir "${TMPDIR:-/tmp}/motionbase-site"
# every compiled kernel built once, before the tests (else several test processes compile the same
# kernels at once), in one process per core (168 s on the 2-core host of 2026-12-22, against 188 s
# for one process per machine, which compiled the kernels both machines share twice)
motionbase compile --jobs "$(nproc)" | tail -n 1   # the parts on stderr, the total here
# two cores: the tests in parallel, then the few that assert wall-clock timing (a live loop's rate, a
# stream paced at real time) alone, so that nothing else competes for the cores under them
# (status 5: the arguments selected no test of that kind)
python -m pytest -q -n auto -m "not realtime" "$@" || [ $? -eq 5 ]
python -m pytest -q -m realtime "$@" || [ $? -eq 5 ]
