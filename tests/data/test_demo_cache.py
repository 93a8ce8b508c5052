"""Unpacking the demo into the cache: reused when complete, redone when interrupted, clear when corrupt."""

from __future__ import annotations

import pytest

from xhgp.data import demo
from xhgp.errors import UserError


def test_unpacks_once_and_reuses(monkeypatch, tmp_path):
    monkeypatch.setenv("XHGP_CACHE", str(tmp_path))
    first = demo.demo_dataroot()
    assert (first / "v1.0-mini" / "sample.json").is_file()
    marker = first / "v1.0-mini" / "sample.json"
    stamp = marker.stat().st_mtime_ns
    assert demo.demo_dataroot() == first
    assert marker.stat().st_mtime_ns == stamp
    assert str(first).startswith(str(tmp_path))


def test_incomplete_unpacking_is_redone(monkeypatch, tmp_path):
    monkeypatch.setenv("XHGP_CACHE", str(tmp_path))
    root = demo.demo_dataroot()
    (root / ".unpacked").unlink()
    (root / "v1.0-mini" / "sample.json").write_text("[truncated")
    again = demo.demo_dataroot()
    assert again == root
    assert (again / "v1.0-mini" / "sample.json").read_text().startswith("[{")


def test_corrupt_archive_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setenv("XHGP_CACHE", str(tmp_path / "cache"))
    bad = tmp_path / "bad.tar.xz"
    bad.write_bytes(demo.DEMO_ARCHIVE.read_bytes()[:5000])
    with pytest.raises(UserError, match="corrupt"):
        demo.demo_dataroot(bad)
    with pytest.raises(UserError, match="missing"):
        demo.demo_dataroot(tmp_path / "absent.tar.xz")
