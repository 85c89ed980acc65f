"""The Rerun viewer: ``aavsim view`` (a run's log, native or web) and live viewers for a run.

Every viewer aavsim starts runs with Rerun's analytics off (``CI=1`` in its environment, which
Rerun's analytics treat as opted out) and binds to localhost unless told otherwise; ports are
checked before the viewer starts, so a busy port is one line, not the viewer's own error.
"""

from __future__ import annotations

import errno
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.parse
from pathlib import Path

from aavsim.errors import ConfigError

RRD_NAME = "episode.rrd"
#: Default ports of Rerun's web viewer (HTTP) and its gRPC log server.
WEB_PORT = 9090
GRPC_PORT = 9876
LOCALHOST = "127.0.0.1"
#: Seconds to wait for a spawned viewer to listen, and for a connection to a running one.
SPAWN_TIMEOUT_S = 20.0
CONNECT_TIMEOUT_S = 3.0
GRPC_SCHEMES = ("rerun", "rerun+http", "rerun+https")


def _rerun_cli() -> list[str]:
    exe = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    if Path(exe).exists():
        return [exe]
    return [sys.executable, "-m", "rerun"]


def _has_display() -> bool:
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def viewer_env() -> dict[str, str]:
    """The environment of a viewer aavsim starts: analytics off (runs stay offline)."""
    env = {k: v for k, v in os.environ.items() if k != "FORCE_RERUN_ANALYTICS"}
    env["CI"] = "1"
    return env


def check_port_free(bind: str, port: int, option: str) -> None:
    """Refuse a port another program listens on (or one this host cannot bind).

    Raises:
        ConfigError: ``"aavsim view: --port: port 9090 on 127.0.0.1 is in use; ..."``.
    """
    family = socket.AF_INET6 if ":" in bind else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as sock:
        try:
            sock.bind((bind, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                why = f"port {port} on {bind} is in use; pick another with {option}"
            else:
                why = f"cannot listen on {bind}:{port} ({exc.strerror})"
            raise ConfigError("aavsim view", option, why) from None


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((LOCALHOST, 0))
        return int(sock.getsockname()[1])


def _listening(host: str, port: int, timeout_s: float) -> OSError | None:
    """``None`` when something accepts a TCP connection at host:port, else the error."""
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            return None
    except OSError as exc:
        return exc


def grpc_url(address: str) -> tuple[str, str, int]:
    """``rerun+http://HOST:PORT/proxy`` (or ``HOST:PORT``, or a port) -> (url, host, port).

    Raises:
        ConfigError: ``--rerun-connect``: not such an address.
    """
    text = address.strip()
    if text.isdigit():
        text = f"{LOCALHOST}:{text}"
    if "://" not in text:
        text = f"rerun+http://{text}/proxy"
    bad = ConfigError("--rerun-connect", address, "expected rerun+http://HOST:PORT/proxy, HOST:PORT "
                      "or a port")
    try:
        parts = urllib.parse.urlsplit(text)
        host, port = parts.hostname, parts.port
    except ValueError:
        raise bad from None
    if parts.scheme not in GRPC_SCHEMES or parts.path != "/proxy" or not host or port is None:
        raise bad
    return text, host, port


def connect_viewer(address: str) -> str:
    """Check that a Rerun viewer listens at ``address``; returns its gRPC URL.

    Raises:
        ConfigError: a malformed address, or nothing answers there.
    """
    url, host, port = grpc_url(address)
    err = _listening(host, port, CONNECT_TIMEOUT_S)
    if err is not None:
        why = "timed out" if isinstance(err, TimeoutError) else (err.strerror or str(err))
        raise ConfigError("--rerun-connect", address, f"no Rerun viewer listens at {host}:{port} "
                          f"({why}); start one with `rerun` or leave out --rerun-connect")
    return url


def spawn_viewer() -> str:
    """Start a native Rerun viewer on a free localhost port for this run; returns its gRPC URL.

    The viewer is detached (its own session) so it stays open after the episode.

    Raises:
        ConfigError: no display, or the viewer did not start listening.
    """
    if not _has_display():
        raise ConfigError("--rerun-spawn", "viewer", "no display (DISPLAY/WAYLAND_DISPLAY unset) for "
                          "a native viewer; use --rerun-connect ADDR or `aavsim view --web` after "
                          "the run")
    port = _free_port()
    cmd = [*_rerun_cli(), "--port", str(port), "--bind", LOCALHOST, "--expect-data-soon"]
    try:
        proc = subprocess.Popen(cmd, env=viewer_env(), stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
    except OSError as exc:
        raise ConfigError("--rerun-spawn", "viewer", f"cannot start `rerun` ({exc.strerror})") from None
    deadline = time.monotonic() + SPAWN_TIMEOUT_S
    while _listening(LOCALHOST, port, 0.5) is not None:
        code = proc.poll()
        if code is not None or time.monotonic() > deadline:
            if code is None:
                proc.kill()
            why = f"exited with code {code}" if code is not None else f"not listening after {SPAWN_TIMEOUT_S:g} s"
            raise ConfigError("--rerun-spawn", "viewer", f"the Rerun viewer did not start ({why})")
        time.sleep(0.1)
    return f"rerun+http://{LOCALHOST}:{port}/proxy"


def view(run_dir: Path, web: bool = False, *, web_port: int = WEB_PORT, grpc_port: int = GRPC_PORT,
         bind: str = LOCALHOST) -> int:
    """Open a run's ``episode.rrd`` in the Rerun viewer (``aavsim view DIR [--web]``).

    Native viewer where there is a display; ``web=True`` serves Rerun's web viewer (HTTP on
    ``web_port``, its gRPC log server on ``grpc_port``, both bound to ``bind``) and prints its
    address, then blocks until interrupted.

    Returns:
        The viewer's exit code.

    Raises:
        ConfigError: no ``episode.rrd`` in ``run_dir``, no display and ``web`` not set, or a port
            in use.
    """
    run_dir = Path(run_dir)
    rrd = run_dir / RRD_NAME if run_dir.is_dir() else run_dir
    if not rrd.is_file():
        raise ConfigError(str(run_dir), RRD_NAME,
                          "no Rerun log here (run `aavsim run --out DIR` without --no-rerun)")
    if web:
        check_port_free(bind, web_port, "--port")
        check_port_free(bind, grpc_port, "--grpc-port")
        cmd = [*_rerun_cli(), "--web-viewer", "--web-viewer-port", str(web_port), "--port",
               str(grpc_port), "--bind", bind, str(rrd)]
        host = "localhost" if bind in (LOCALHOST, "localhost") else bind
        url = (f"http://{host}:{web_port}/?url=rerun%2Bhttp%3A%2F%2F{host}%3A{grpc_port}%2Fproxy")
        print(f"serving the Rerun web viewer for {rrd} at {url} (Ctrl-C to stop)", flush=True)
    else:
        if not _has_display():
            raise ConfigError("aavsim view", "--web",
                              "no display (DISPLAY/WAYLAND_DISPLAY unset); use --web to serve the "
                              "web viewer on localhost")
        cmd = [*_rerun_cli(), "--bind", bind, str(rrd)]
    try:
        return subprocess.call(cmd, env=viewer_env())
    except KeyboardInterrupt:
        return 0
