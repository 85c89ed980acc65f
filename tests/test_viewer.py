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
