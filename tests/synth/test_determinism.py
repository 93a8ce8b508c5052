"""The same seed gives byte-identical datasets; another seed gives other traffic."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from tests.conftest import make_small_town


def _digests(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def test_same_seed_gives_identical_files(small_town, tmp_path):
    again = tmp_path / "again"
    make_small_town(again)
    first, second = _digests(small_town), _digests(again)
    assert len(first) == 13 + 4 + 2 + 6  # tables, four expansion maps, split file, map PNG, xhgp-resim/
    assert first == second


@pytest.mark.slow  # a second SUMO run (the first determinism test already simulates twice)
def test_another_seed_gives_other_traffic(small_town, tmp_path):
    other = tmp_path / "other"
    make_small_town(other, seed=11)
    a, b = _digests(small_town), _digests(other)
    assert a["v1.0-trainval/sample_annotation.json"] != b["v1.0-trainval/sample_annotation.json"]
    assert (
        a["maps/expansion/singapore-onenorth.json"] == b["maps/expansion/singapore-onenorth.json"]
    )  # one town
