"""A full disk (or any I/O error) while writing a run's outputs is one clear error, and nothing half-written
is kept: no temporary folder, no partial PNG, the previous outputs untouched."""

from __future__ import annotations

import errno
import json
from pathlib import Path

import pytest

from runner.single import outputs
from runner.single.outputs import add_figures, write_outputs
from runner.single.report import report_json, validate_report
from runner.single.run import Runner
from xhgp.errors import UserError
from xhgp.finite_json import finite_only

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


def _strict(text: str) -> dict:
    def refuse(name):
        raise AssertionError(f"{name} is not JSON")

    return json.loads(text, parse_constant=refuse)


def test_a_report_with_an_infinite_loss_is_valid_json_with_the_reason(tmp_path, result, monkeypatch):
    def with_infinity(run):
        report = report_json(run)
        report["variants"][0]["counterfactual"]["bc_loss"] = float("inf")
        report["variants"][0]["counterfactual"]["accuracy"]["minADE_5"] = float("nan")
        return report

    monkeypatch.setattr(outputs, "report_json", with_infinity)
    write_outputs(result, tmp_path / "r", figures=False)
    written = _strict((tmp_path / "r" / "report.json").read_text())
    written_cf = written["variants"][0]["counterfactual"]
    assert written_cf["bc_loss"] is None and written_cf["accuracy"]["minADE_5"] is None
    assert written["non_finite"] == {
        "variants[0].counterfactual.bc_loss": "inf",
        "variants[0].counterfactual.accuracy.minADE_5": "nan",
    }
    validate_report(written)  # the published schema allows the reasons


def test_finite_only_finds_every_non_finite_number_and_touches_nothing_else():
    clean, found = finite_only({"a": [1.0, -float("inf"), {"b": float("nan")}], "c": "inf", "d": 0})
    assert clean == {"a": [1.0, None, {"b": None}], "c": "inf", "d": 0}
    assert found == {"a[1]": "-inf", "a[2].b": "nan"}
