"""A full disk (or any I/O error) while writing a run's outputs is one clear error, and nothing half-written
is kept: no temporary folder, no partial PNG, the previous outputs untouched."""

from __future__ import annotations

import errno
from pathlib import Path

import pytest

from runner.single import outputs
from runner.single.outputs import add_figures, write_outputs
from runner.single.run import Runner
from xhgp.errors import UserError

IDENTITY = Path(__file__).resolve().parents[3] / "scenarios" / "examples" / "identity_edits.yaml"


@pytest.fixture(scope="module")
def result(demo_cache):
    runner = Runner.from_checkpoint(noise_seeds=0, resimulate=False)
    return runner.run_all(IDENTITY)[0]


def _full_disk_on(name: str, monkeypatch) -> None:
    real = Path.write_text

    def write_text(self, *args, **kwargs):
        if self.name == name:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", write_text)


def test_a_full_disk_while_writing_a_report_keeps_the_previous_one(tmp_path, result, monkeypatch):
    target = tmp_path / "out" / "identity-edits"
    write_outputs(result, target, figures=False)
    before = (target / "report.json").read_bytes()
    _full_disk_on("report.md", monkeypatch)
    with pytest.raises(UserError, match="the disk is full; nothing half-written was kept"):
        write_outputs(result, target, figures=False)
    assert sorted(p.name for p in target.parent.iterdir()) == ["identity-edits"]  # no .tmp- folder
    assert (target / "report.json").read_bytes() == before


def test_a_full_disk_while_drawing_figures_leaves_no_partial_png(tmp_path, result, monkeypatch):
    target = tmp_path / "identity-edits"
    write_outputs(result, target, figures=False)
    report = (target / "report.md").read_text()

    def half_drawn(result, folder):
        (folder / "identity-edits-x.png").write_bytes(b"\x89PNG half")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(outputs, "variant_figures", half_drawn)
    with pytest.raises(UserError, match=r"could not write the figures .* the disk is full"):
        add_figures(result, target)
    assert sorted(p.name for p in target.iterdir()) == ["report.json", "report.md"]
    assert (target / "report.md").read_text() == report
