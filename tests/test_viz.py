"""The meshcat view: the HTML animation in a real headless Chromium, the live server's lifetime,
and the arrow geometry against hand calculations."""

from __future__ import annotations

import base64
import io
import os
import re
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from motionbase import inverse_kinematics, manoeuvre, noc
from motionbase.cli import main
from motionbase.viz import MotionBaseVisualizer, arrow_pose, default_force_scale

DOCS_SCREENSHOT = Path(__file__).resolve().parents[1] / "docs" / "view_rph.png"


def test_arrow_pose_puts_y_along_the_direction():
    for d in ([0.0, 0.0, 1.0], [1.0, -2.0, 0.5], [0.0, 0.0, -3.0], [0.3, 0.1, 2.0]):
        T = arrow_pose(np.array([1.0, 2.0, 3.0]), np.array(d))
        R = T[:3, :3]
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1.0)
        assert np.allclose(R[:, 1], np.array(d) / np.linalg.norm(d))
        assert np.allclose(T[:3, 3], [1.0, 2.0, 3.0])


def test_default_force_scale():
    assert default_force_scale(np.array([[100.0, -400.0, 50.0]]), length=0.8) == pytest.approx(0.002)
    assert default_force_scale(np.zeros((2, 3))) == 0.0
    assert default_force_scale(None) == 0.0


def test_urdf_legs_overlap_at_every_manoeuvre_pose(params):
    """The drawn cylinder and rod of a leg together reach further than the leg is long."""
    from motionbase.urdf import visual_leg_length

    c = visual_leg_length(params)
    for name in ("heave", "roll", "pitch", "rph"):
        q = inverse_kinematics(params, manoeuvre(name).x).q
        assert 2 * c > q.max()


# -- live server -------------------------------------------------------------
def _children(pid: int) -> list[int]:
    kids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.append(int(entry.name))
    return kids


def _listeners(port: int) -> set[int]:
    """The processes with a listening TCP socket on ``port`` (from /proc/net/tcp and their fds)."""
    inodes = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            f = row.split()
            if int(f[1].rsplit(":", 1)[1], 16) == port and f[3] == "0A":   # 0A: LISTEN
                inodes.add(f[9])
    pids = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fds = list((entry / "fd").iterdir())
            except OSError:
                continue
            for fd in fds:
                try:
                    link = os.readlink(fd)
                except OSError:   # closed meanwhile
                    continue
                if link.startswith("socket:[") and link[8:-1] in inodes:
                    pids.add(int(entry.name))
    return pids


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _start_view(*args: str) -> subprocess.Popen:
    """``motionbase view`` of the heave manoeuvre played until stopped, with faulthandler on (for
    :func:`_ended_or_stacks`)."""
    return subprocess.Popen([sys.executable, "-m", "motionbase.cli", "view", "--manoeuvre", "heave",
                             "--loops", "0", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=dict(os.environ, PYTHONFAULTHANDLER="1"))


def _ended_or_stacks(proc: subprocess.Popen, timeout: float) -> tuple[str, str]:
    """The output of a view process that was told to stop; if it has not ended within ``timeout`` s,
    a failure with every thread's stack where it hangs (it runs with PYTHONFAULTHANDLER, so SIGABRT
    makes faulthandler print them)."""
    try:
        return proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGABRT)
        out, err = proc.communicate(timeout=30)
        pytest.fail(f"view did not end within {timeout:g} s of the signal; stdout {out!r}; "
                    f"stacks:\n{err[-4000:]}")


@pytest.mark.parametrize("how", [signal.SIGINT, signal.SIGTERM])
def test_live_server_serves_the_viewer_and_stops_cleanly(how):
    proc = _start_view("--samples", "31")
    try:
        line = proc.stdout.readline()
        m = re.search(r"(http://127\.0\.0\.1:\d+/static/)", line)
        assert m, f"no viewer URL in {line!r} (stderr: {proc.stderr.read() if proc.poll() else ''})"
        url = m.group(1)
        page = urllib.request.urlopen(url, timeout=10).read().decode()
        assert "MeshCat.Viewer" in page
        script = urllib.request.urlopen(url + "main.min.js", timeout=10).read()
        assert len(script) > 100_000  # the viewer's own code, served locally
        servers = _children(proc.pid)
        assert servers and all(_alive(s) for s in servers)
        time.sleep(0.5)  # let it play a little
        proc.send_signal(how)
        out, err = _ended_or_stacks(proc, 30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "stopped" in out
    assert not any(_alive(s) for s in servers)
    try:
        urllib.request.urlopen(url, timeout=5)
    except urllib.error.URLError:
        pass   # nobody serves the port any more
    else:      # meshcat takes the first free port from 7000: another test's viewer may have it now
        owners = _listeners(int(re.search(r":(\d+)/", url).group(1)))
        assert owners and not owners & {proc.pid, *servers}, f"the stopped viewer still serves {url}"


def test_play_keeps_real_time_and_skips_frames_when_behind(params):
    """A fake clock: drawing takes no time -> every frame; drawing takes 2.5 frame periods
    -> about every third frame, and the last one still shown at the end."""
    traj = manoeuvre("heave", samples=31)
    with MotionBaseVisualizer(params) as vis:
        now = [0.0]

        def sleep(dt):
            assert dt >= 0
            now[0] += dt

        assert vis.play(traj.t, traj.x, clock=lambda: now[0], sleep=sleep) == 31
        assert now[0] == pytest.approx(traj.t[-1])

        period = traj.t[1] - traj.t[0]
        ticks = [0.0]

        def slow_clock():  # every reading after a draw has cost 2.5 periods
            ticks[0] += 1.25 * period
            return ticks[0]

        drawn = vis.play(traj.t, traj.x, clock=slow_clock, sleep=lambda dt: None)
        assert 8 <= drawn <= 14
        with pytest.raises(ValueError, match="increasing"):
            vis.play(traj.t[::-1], traj.x)
        with pytest.raises(ValueError, match="shape"):
            vis.display(traj.x[0], forces=np.ones(2))
    assert vis.server_process.poll() is not None


def test_a_stalled_server_stops_the_player_with_an_error_not_a_hang(params):
    """The meshcat server stopped (SIGSTOP) while playing for ever: the player raises
    ViewerServerError within the socket's bound (``server_timeout``, here 2 s rather than the
    default's 10 s), and close() still ends the stopped server, at once (it continues it after
    SIGTERM; a stopped process acts on no signal but SIGKILL and SIGCONT)."""
    from motionbase.viz import SERVER_TIMEOUT_MS, ViewerServerError

    assert MotionBaseVisualizer.__init__.__defaults__[-1] == SERVER_TIMEOUT_MS / 1000
    traj = manoeuvre("heave", samples=31)
    vis = MotionBaseVisualizer(params, server_timeout=2.0)
    server = vis.server_process
    try:
        os.kill(server.pid, signal.SIGSTOP)
        t0 = time.monotonic()
        with pytest.raises(ViewerServerError, match="did not answer within 2 s"):
            vis.play(traj.t, traj.x, loops=0)
        waited = time.monotonic() - t0
        assert 1.5 < waited < 2.0 + 20
    finally:
        vis.close()
    # ended by the SIGTERM, not by the SIGKILL close() sends a server that is still there after 5 s
    assert server.poll() == -signal.SIGTERM, server.returncode
    with pytest.raises(ValueError, match="server_timeout"):
        MotionBaseVisualizer(params, server_timeout=0.0)


def test_cli_view_rejects_bad_options(capsys):
    assert main(["view", "--manoeuvre", "roll", "--html", "out.txt"]) == 2
    assert main(["view", "--manoeuvre", "roll", "--speed", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "*.html" in err[0] and "--speed" in err[1]


# -- the HTML page in a real browser -----------------------------------------
from browser import _chrome, _frame, _frame_now, _open_animation  # noqa: E402


def _orange(img: np.ndarray) -> np.ndarray:
    """Pixels of the platform's orange (0.95, 0.55, 0.15), however lit."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 0.35) & (r > 1.4 * g) & (g > 1.5 * b) & (g > 0.15)


@pytest.mark.browser
@pytest.mark.parametrize("name", ["heave", "rph"])
def test_html_animation_in_headless_chromium(tmp_path, name):
    page = tmp_path / f"{name}.html"
    assert main(["view", "--manoeuvre", name, "--samples", "61", "--html", str(page)]) == 0
    html = page.read_text()
    # self-contained: no external script, style sheet or image to fetch
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=", html)
    browser = _chrome()
    try:
        browser.get(page.as_uri())
        for _ in range(100):  # wait until the animation is loaded
            if browser.execute_script("return viewer.animator.actions.length") > 0:
                break
            time.sleep(0.1)
        duration = browser.execute_script("return viewer.animator.duration")
        assert duration == pytest.approx(3.0)
        start, middle, end = (_frame(browser, t) for t in (0.0, 1.5, 3.0))
        if name == "rph":
            browser.save_screenshot(str(tmp_path / "page.png"))
    finally:
        browser.quit()
    for img in (start, middle, end):
        assert img.std() > 0.05 and len(np.unique((img * 255).astype(int).reshape(-1, 3), axis=0)) > 200
        assert _orange(img).sum() > 2000  # the platform is drawn
    changed = np.abs(start - end).max(-1) > 0.1
    assert changed.mean() > 0.01  # the two animation times differ
    rows_start, rows_end = np.nonzero(_orange(start))[0], np.nonzero(_orange(end))[0]
    if name == "heave":  # the platform rises 0.4 m: its image moves up the screen
        assert rows_end.mean() < rows_start.mean() - 10
    if name == "rph" and os.environ.get("MOTIONBASE_UPDATE_DOCS"):
        import matplotlib.image as mpimg

        mpimg.imsave(DOCS_SCREENSHOT, middle)


def _commands(html: str) -> list[dict]:
    import umsgpack

    blobs = re.findall(r'data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


@pytest.mark.browser
@pytest.mark.realtime   # pictures of a platform moving in real time
def test_live_viewer_shows_the_machine_moving_in_headless_chromium(tmp_path):
    """The live page, fed over the websocket while the CLI plays the heave manoeuvre.

    Played at half speed (a 6 s loop) and pictured four times: one capture takes 1-2 s in
    software-rendered Chromium, so two pictures could fall a whole loop apart and look alike.
    """
    proc = _start_view("--samples", "61", "--speed", "0.5")
    browser = None
    try:
        url = re.search(r"(http://\S+)", proc.stdout.readline()).group(1)
        browser = _chrome()
        browser.get(url)
        frames = []
        for _ in range(100):
            time.sleep(0.3)
            img = _frame_now(browser)
            if _orange(img).sum() > 2000:
                frames.append(img)
                if len(frames) == 4:
                    break
        assert len(frames) == 4, "the live page never showed the platform"
        # the platform heaves 0.4 m: its picture moves up and down the screen between the captures
        rows = [np.nonzero(_orange(img))[0].mean() for img in frames]
        assert max(rows) - min(rows) > 10, rows
        low, high = frames[int(np.argmax(rows))], frames[int(np.argmin(rows))]
        assert (np.abs(low - high).max(-1) > 0.1).mean() > 0.002
    finally:
        if browser is not None:
            browser.quit()
        proc.send_signal(signal.SIGINT)
        _ended_or_stacks(proc, 30)
    assert proc.returncode == 0


def test_html_animation_moves_the_platform_as_the_kinematics_say(params, tmp_path):
    """The platform plate's keyframes in the page, against p + R (0, 0, 0.03) by hand."""
    from motionbase.viz import write_html

    traj = manoeuvre("rph", samples=11)
    html = write_html(tmp_path / "p.html", params, traj.t, traj.x, noc.leg_forces(params, traj))
    assert (tmp_path / "p.html").read_text() == html
    (anim,) = [c for c in _commands(html) if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    assert sum("/forces/" in p for p in clips) >= 6 * 3  # push/pull arrows of three legs
    plate = next(c for p, c in clips.items() if p.endswith("visuals/platform_0"))
    track = next(t for t in plate["tracks"] if t["name"] == ".position")
    times = [k["time"] for k in track["keys"]]
    assert times == pytest.approx(traj.t - traj.t[0])
    for key, (h, phi, psi) in zip(track["keys"], traj.x, strict=True):
        cx, sx, cy, sy = np.cos(phi), np.sin(phi), np.cos(psi), np.sin(psi)
        R = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]]) @ np.array([[cy, 0, sy], [0, 1, 0],
                                                                           [-sy, 0, cy]])
        assert np.allclose(key["value"], np.array([0, 0, h]) + R @ [0, 0, 0.03], atol=1e-9)


def test_other_parameters_draw_their_own_machine(other_params):
    traj = manoeuvre("roll", samples=5, heave=float(np.mean(other_params.heave_range)),
                     heave_range=tuple(other_params.heave_range))
    with MotionBaseVisualizer(other_params) as vis:
        vis.display(traj.x[2], noc.leg_forces(other_params, traj)[2])
        assert vis.force_scale > 0


def test_a_given_viewer_is_drawn_into_and_left_running(params):
    import contextlib

    import meshcat

    with contextlib.redirect_stdout(io.StringIO()):
        viewer = meshcat.Visualizer()
    try:
        with MotionBaseVisualizer(params, viewer=viewer) as vis:
            assert vis.server_process is None and vis.url == viewer.url()
            vis.display(np.array([1.2, 0.1, -0.1]), np.array([3000.0, -500.0, 800.0]))
        assert viewer.window.server_proc.poll() is None  # not ours to stop
        html = viewer.static_html()
        paths = {c.get("path") for c in _commands(html)}
        assert any(p and p.endswith("visuals/platform_0") for p in paths)
        assert any(p and "/forces/leg2/pull" in p for p in paths)
    finally:
        viewer.window.server_proc.kill()
        viewer.window.server_proc.wait()


def test_workspace_box_maps_poses_and_draws_the_boundary(params, tmp_path):
    from motionbase.viz import WorkspaceBox
    from motionbase.workspace import build_workspace, workspace_grid

    box = WorkspaceBox(params, roll=(-1.0, 1.0), pitch=(-0.5, 0.5), origin=(2.0, 0.0, 0.1), width=1.0,
                       height=1.0)  # 0.5 m per rad, 2.5 m per m of heave
    np.testing.assert_allclose(box.place([1.2, 0.2, -0.4])[0], [2.1, -0.2, 0.6], atol=1e-15)
    assert box.corners().shape == (24, 3)
    with MotionBaseVisualizer(params) as vis:
        drawn = vis.show_workspace(n=15)
    g = workspace_grid(build_workspace(params), 15, capability=False)
    assert drawn == g.boundary.sum() > 0


@pytest.mark.browser
def test_view_workspace_in_headless_chromium(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("[legs]\nlength_range = [0.7, 1.9]\n[joints]\nplatform_cone_deg = 80.0\n")
    pages = {}
    for flag in ((), ("--workspace",)):
        page = tmp_path / f"w{len(flag)}.html"
        assert main(["view", "--manoeuvre", "rph", "--samples", "31", "--params", str(f), "--html", str(page),
                     *flag]) == 0
        pages[bool(flag)] = page
    browser = _chrome()
    try:
        _open_animation(browser, pages[True])
        start, end = _frame(browser, 0.0), _frame(browser, 3.0)
        if os.environ.get("MOTIONBASE_UPDATE_DOCS"):
            import matplotlib.image as mpimg

            mpimg.imsave(DOCS_SCREENSHOT.with_name("view_workspace.png"), _frame(browser, 1.5))
        _open_animation(browser, pages[False])
        plain = _frame(browser, 0.0)
    finally:
        browser.quit()
    def cloud(img):  # warm or green pixels: the boundary points (the sky and floor are blue)
        r, g, b = img[..., 0], img[..., 1], img[..., 2]
        return ((r > b + 0.08) | (g > b + 0.08)) & ~_orange(img)

    right = slice(int(0.6 * start.shape[1]), None)
    assert cloud(start[:, right]).sum() > 800 and cloud(plain[:, right]).sum() < 100
    red = (end[..., 0] > 0.5) & (end[..., 1] < 0.25) & (end[..., 2] < 0.25)
    red0 = (start[..., 0] > 0.5) & (start[..., 1] < 0.25) & (start[..., 2] < 0.25)
    cols0, cols1 = np.nonzero(red0[:, right])[1], np.nonzero(red[:, right])[1]
    assert cols0.size > 20 and cols1.size > 20  # the pose marker, at the start and at the end of RPH
    assert abs(cols1.mean() - cols0.mean()) > 5  # it moves with the motion (roll -30 -> +30 deg)


@pytest.mark.browser
def test_view_workspace_of_the_stewart_platform_in_headless_chromium(tmp_path):
    """The constant-orientation workspace beside the Stewart platform: a green cloud (its boundary is
    the legs' length range) right of the machine that the page without --workspace lacks, and the red
    marker rising with the platform's centre on the heave manoeuvre."""
    stewart = str(Path(__file__).resolve().parents[1] / "examples" / "stewart.toml")
    pages = {}
    for flag in ((), ("--workspace",)):
        page = tmp_path / f"s{len(flag)}.html"
        assert main(["view", "--params", stewart, "--manoeuvre", "heave", "--samples", "31", "--html",
                     str(page), *flag]) in (0, None)
        pages[bool(flag)] = page
    browser = _chrome()
    try:
        _open_animation(browser, pages[True])
        frames = {t: _frame(browser, t) for t in (0.0, 0.75, 2.25)}
        if os.environ.get("MOTIONBASE_UPDATE_DOCS"):
            import matplotlib.image as mpimg

            mpimg.imsave(DOCS_SCREENSHOT.with_name("view_workspace_stewart.png"), frames[0.75])
        _open_animation(browser, pages[False])
        plain = _frame(browser, 0.0)
    finally:
        browser.quit()

    def green(img):
        r, g, b = img[..., 0], img[..., 1], img[..., 2]
        return (g > r + 0.15) & (g > b + 0.15)

    def red(img):
        return (img[..., 0] > 0.5) & (img[..., 1] < 0.25) & (img[..., 2] < 0.25)

    right = slice(int(0.6 * plain.shape[1]), None)
    assert green(frames[0.0][:, right]).sum() > 500 and green(plain[:, right]).sum() < 50
    rows = {t: np.nonzero(red(img[:, right]))[0] for t, img in frames.items()}
    assert all(r.size > 10 for r in rows.values())
    assert abs(rows[0.75].mean() - rows[2.25].mean()) > 3   # the marker moves with the heave


def test_the_stewart_colour_names_name_the_drawn_colours():
    """The legend's words are matplotlib's own names of the colours drawn (``tab:<name>``)."""
    from matplotlib.colors import to_rgb

    from motionbase.viz import STEWART_COLOUR_NAMES, stewart_colours
    from motionbase.workspace.plots import STEWART_KINDS

    assert len(STEWART_COLOUR_NAMES) == len(STEWART_KINDS) == len(stewart_colours())
    for name, rgb in zip(STEWART_COLOUR_NAMES, stewart_colours(), strict=True):
        np.testing.assert_allclose(to_rgb(f"tab:{name}"), rgb, atol=1e-12)


def test_the_batched_animation_is_meshcats_own(params):
    """animate() records the transforms and turns them into keyframes at once, and packs them with
    msgpack's C extension: the same keyframes as meshcat's own frame-by-frame animation (its
    js_position and js_quaternion per matrix; quaternions equal up to the sign, which is the same
    rotation), and the same MessagePack bytes as meshcat's u-msgpack for the command."""
    import msgpack
    import umsgpack
    from meshcat.animation import Animation
    from meshcat.commands import SetAnimation

    traj = manoeuvre("rph", samples=41)
    f = noc.leg_forces(params, traj)
    with MotionBaseVisualizer(params) as vis:
        ours = vis.animate(traj.t, traj.x, f).lower()
        ref = Animation(default_framerate=1)
        qs = vis._tree_configuration(traj.x)
        for i in range(len(traj.t)):
            with ref.at_frame(vis.viewer, float(traj.t[i] - traj.t[0])) as frame:
                vis._draw(frame, qs[i], f[i], vis._frame_property)
        theirs = ref.lower()
        cmd = SetAnimation(ref, play=True, repetitions=3).lower()
        assert msgpack.packb(cmd, use_bin_type=True) == umsgpack.packb(cmd)
    by_path = {c["path"]: {t["name"]: t for t in c["clip"]["tracks"]} for c in theirs}
    assert {c["path"] for c in ours} == set(by_path)
    n = 0
    for c in ours:
        for track in c["clip"]["tracks"]:
            ref_track = by_path[c["path"]][track["name"]]
            assert [k["time"] for k in track["keys"]] == [k["time"] for k in ref_track["keys"]]
            a = np.array([k["value"] for k in track["keys"]], float)
            b = np.array([k["value"] for k in ref_track["keys"]], float)
            if track["name"] == ".quaternion":
                b *= np.sign(np.einsum("ij,ij->i", a, b))[:, None]
            assert np.abs(a - b).max() < 1e-9, (c["path"], track["name"])
            n += 1
    assert n > 50


# -- where the viewer listens ---------------------------------------------------
def _proc_listening(pid: int) -> set[tuple[str, int]]:
    """The listening TCP sockets ``(address, port)`` of process ``pid`` from /proc: its socket inodes
    (``/proc/PID/fd``) looked up in ``/proc/net/tcp`` and ``tcp6`` (addresses in hex, by 32-bit word in
    the host's byte order)."""
    import socket as so

    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            link = os.readlink(fd)
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    found = set()
    for table, family in (("/proc/net/tcp", so.AF_INET), ("/proc/net/tcp6", so.AF_INET6)):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            f = row.split()
            if f[3] != "0A" or f[9] not in inodes:   # 0A: LISTEN
                continue
            hexaddr, port = f[1].rsplit(":", 1)
            raw = bytes.fromhex(hexaddr)
            raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4)) if sys.byteorder == "little" \
                else raw
            found.add((so.inet_ntop(family, raw), int(port, 16)))
    return found


def _listening(pid: int) -> set[tuple[str, int]]:
    """The listening TCP sockets of ``pid``: by psutil when installed (and then /proc must agree), else
    from /proc."""
    try:
        import psutil
    except ImportError:
        return _proc_listening(pid)
    found = {(c.laddr.ip, c.laddr.port) for c in psutil.Process(pid).net_connections("inet")
             if c.status == psutil.CONN_LISTEN}
    assert found == _proc_listening(pid)
    return found


def test_the_viewer_server_listens_on_127_0_0_1_only(params):
    """meshcat 0.3.2's own server listens on 0.0.0.0 and :: (its tornado ``listen(port)``); ours on
    127.0.0.1 only, the page and the drawing commands' socket alike; and it is gone after close()."""
    from motionbase.viz import visualizer_for

    vis = visualizer_for(params)
    server = vis.server_process
    try:
        assert vis.url.startswith("http://127.0.0.1:")
        page_port = int(re.search(r":(\d+)/static/", vis.url).group(1))
        sockets = _listening(server.pid)
        assert page_port in {port for _, port in sockets} and len(sockets) == 2   # the page, the zmq socket
        assert {address for address, _ in sockets} == {"127.0.0.1"}, sockets
        page = urllib.request.urlopen(vis.url, timeout=10).read().decode()
        assert "MeshCat.Viewer" in page
        vis.display(np.array([1.2, 0.1, -0.1]))
    finally:
        vis.close()
    assert server.poll() is not None and not _alive(server.pid)


def test_view_listens_on_127_0_0_1_unless_told_otherwise():
    """``motionbase view`` as a user runs it: every listening socket of its meshcat server on 127.0.0.1
    (none on 0.0.0.0 or ::); ``--view-host localhost`` still this computer only."""
    for extra in ((), ("--view-host", "localhost")):
        proc = _start_view("--samples", "31", *extra)
        servers: list[int] = []
        try:
            line = proc.stdout.readline()
            m = re.search(r"(http://\S+/static/)", line)
            assert m, f"no viewer URL in {line!r} (stderr: {proc.stderr.read() if proc.poll() else ''})"
            servers = _children(proc.pid)
            assert len(servers) == 1
            sockets = _listening(servers[0])
            assert sockets, "the server listens nowhere"
            loopback = {"127.0.0.1", "::1"} if extra else {"127.0.0.1"}
            assert {address for address, _ in sockets} <= loopback, sockets
            assert not {address for address, _ in sockets} & {"0.0.0.0", "::"}
            proc.send_signal(signal.SIGINT)
            _ended_or_stacks(proc, 30)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            for pid in servers:   # a server left behind by a failure above is ended here
                if _alive(pid):
                    os.kill(pid, signal.SIGKILL)
        assert proc.returncode == 0
        assert not any(_alive(s) for s in servers)


def test_view_host_that_is_not_this_computers_exits_2(capsys):
    code = main(["view", "--manoeuvre", "heave", "--samples", "5", "--view-host", "192.0.2.1"])
    err = capsys.readouterr().err
    assert code == 2 and "--view-host 192.0.2.1: cannot listen on 192.0.2.1" in err
    assert len(err.strip().splitlines()) == 1
    assert main(["view", "--manoeuvre", "heave", "--view-host", "no-such-host.invalid"]) == 2
    assert "not an address or a known name" in capsys.readouterr().err
