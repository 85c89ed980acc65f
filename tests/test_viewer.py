"""``aavsim view``: clear errors before any viewer starts."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from aavsim.errors import ConfigError
from aavsim.output import viewer


def test_view_errors(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ConfigError, match=r"episode.rrd: no Rerun log here"):
        viewer.view(tmp_path, web=False)
    (tmp_path / "episode.rrd").write_bytes(b"")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    with pytest.raises(ConfigError, match=r"^aavsim view: --web: no display"):
        viewer.view(tmp_path, web=False)


FAKE_RERUN = '''
import json, os, socket, sys, time
args = sys.argv[1:]
port = int(args[args.index("--port") + 1])
with open(os.environ["FAKE_RERUN_LOG"], "w") as f:
    json.dump({"argv": args, "ci": os.environ.get("CI"),
               "force": os.environ.get("FORCE_RERUN_ANALYTICS")}, f)
s = socket.socket()
s.bind((args[args.index("--bind") + 1], port))
s.listen(4)
time.sleep(float(os.environ.get("FAKE_RERUN_LIFE_S", "30")))
'''


@pytest.fixture
def fake_rerun(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A stand-in ``rerun`` that records how it was started and listens on its --port."""
    script = tmp_path / "fake_rerun.py"
    script.write_text(FAKE_RERUN, encoding="utf-8")
    log = tmp_path / "rerun.json"
    monkeypatch.setattr(viewer, "_rerun_cli", lambda: [sys.executable, str(script)])
    monkeypatch.setenv("FAKE_RERUN_LOG", str(log))
    monkeypatch.setenv("FORCE_RERUN_ANALYTICS", "1")
    return log


def test_rerun_spawn_starts_a_viewer_of_its_own_for_this_recording(
        fake_rerun: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import json

    from aavsim.output.recorder import RerunRecorder

    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setenv("FAKE_RERUN_LIFE_S", "3")
    rec = RerunRecorder(None, spawn=True)
    started = json.loads(fake_rerun.read_text())
    port = started["argv"][started["argv"].index("--port") + 1]
    assert started["argv"][started["argv"].index("--bind") + 1] == "127.0.0.1"
    assert port != "9876"  # a free port, not whatever listens on the default one
    assert rec.viewer_urls == [f"rerun+http://127.0.0.1:{port}/proxy"]
    assert (started["ci"], started["force"]) == ("1", None)  # Rerun's analytics off


def test_rerun_spawn_that_never_listens_is_one_error(fake_rerun: Path, monkeypatch: pytest.MonkeyPatch,
                                                     tmp_path: Path) -> None:
    from aavsim.output.recorder import RerunRecorder

    script = tmp_path / "dies.py"
    script.write_text("import sys; sys.exit(3)\n", encoding="utf-8")
    monkeypatch.setattr(viewer, "_rerun_cli", lambda: [sys.executable, str(script)])
    monkeypatch.setenv("DISPLAY", ":99")
    with pytest.raises(ConfigError, match=r"^--rerun-spawn: viewer: the Rerun viewer did not start "
                                          r"\(exited with code 3\)$"):
        RerunRecorder(tmp_path / "episode.rrd", spawn=True)
    assert not (tmp_path / "episode.rrd").exists()


def test_view_web_binds_localhost_on_the_given_ports_with_analytics_off(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    calls: list[tuple[list[str], dict[str, str]]] = []
    monkeypatch.setattr(viewer.subprocess, "call", lambda cmd, env: calls.append((cmd, env)) or 0)
    monkeypatch.setenv("FORCE_RERUN_ANALYTICS", "1")
    (tmp_path / "episode.rrd").write_bytes(b"")
    assert viewer.view(tmp_path, web=True, web_port=9191, grpc_port=9877) == 0
    (cmd, env), = calls
    assert cmd[1:] == ["--web-viewer", "--web-viewer-port", "9191", "--port", "9877", "--bind",
                       "127.0.0.1", str(tmp_path / "episode.rrd")]
    assert env["CI"] == "1" and "FORCE_RERUN_ANALYTICS" not in env
    assert ("at http://localhost:9191/?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A9877%2Fproxy"
            in capsys.readouterr().out)


def test_view_web_with_its_grpc_port_busy_is_refused_before_any_viewer(tmp_path: Path) -> None:
    import socket

    (tmp_path / "episode.rrd").write_bytes(b"")
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        with pytest.raises(ConfigError) as err:
            viewer.view(tmp_path, web=True, web_port=0, grpc_port=port)
    assert str(err.value) == (f"aavsim view: --grpc-port: port {port} on 127.0.0.1 is in use; pick "
                              "another with --grpc-port")


@pytest.mark.parametrize(("address", "url"), [
    ("rerun+http://127.0.0.1:9876/proxy", "rerun+http://127.0.0.1:9876/proxy"),
    ("localhost:9000", "rerun+http://localhost:9000/proxy"),
    ("9000", "rerun+http://127.0.0.1:9000/proxy"),
])
def test_grpc_addresses(address: str, url: str) -> None:
    assert viewer.grpc_url(address)[0] == url


@pytest.mark.parametrize("address", ["not a url!!", "http://h:1/proxy", "rerun+http://h/proxy",
                                     "rerun+http://h:1/x", "h:99999"])
def test_bad_grpc_addresses(address: str) -> None:
    with pytest.raises(ConfigError, match=r"^--rerun-connect: .*: expected rerun\+http://HOST:PORT/proxy"):
        viewer.grpc_url(address)
