"""``aavsim view``: open a run's Rerun log in the native viewer or serve the web viewer."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from aavsim.errors import ConfigError

RRD_NAME = "episode.rrd"


def _rerun_cli() -> list[str]:
    exe = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    if Path(exe).exists():
        return [exe]
    return [sys.executable, "-m", "rerun"]


def _has_display() -> bool:
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def view(run_dir: Path, web: bool = False, *, web_port: int = 9090) -> int:
    """Open a run's ``episode.rrd`` in the Rerun viewer (``aavsim view DIR [--web]``).

    Native viewer where there is a display; ``web=True`` serves Rerun's web viewer on localhost
    and prints its address, then blocks until interrupted.

    Returns:
        The viewer's exit code.

    Raises:
        ConfigError: no ``episode.rrd`` in ``run_dir``, or no display and ``web`` not set.
    """
    run_dir = Path(run_dir)
    rrd = run_dir / RRD_NAME if run_dir.is_dir() else run_dir
    if not rrd.is_file():
        raise ConfigError(str(run_dir), RRD_NAME,
                          "no Rerun log here (run `aavsim run --out DIR` without --no-rerun)")
    if web:
        cmd = [*_rerun_cli(), "--web-viewer", "--web-viewer-port", str(web_port), str(rrd)]
        url = f"http://localhost:{web_port}/?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A9876%2Fproxy"
        print(f"serving the Rerun web viewer for {rrd} at {url} (Ctrl-C to stop)", flush=True)
    else:
        if not _has_display():
            raise ConfigError("aavsim view", "--web",
                              "no display (DISPLAY/WAYLAND_DISPLAY unset); use --web to serve the "
                              "web viewer on localhost")
        cmd = [*_rerun_cli(), str(rrd)]
    try:
        return subprocess.call(cmd)
    except KeyboardInterrupt:
        return 0
