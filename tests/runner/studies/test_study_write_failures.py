"""A full disk while a study writes its report is one clear error; every file there is whole (a previous
one, or none), and running again only writes."""

from __future__ import annotations

import errno

import pytest

from runner.studies import report as study_report
from runner.studies import report_tables
from runner.studies.report import write_studies
from runner.studies.study import run_study
from tests.runner.studies.test_study import small_study
from xhgp.errors import UserError


def test_a_full_disk_while_writing_a_study_report_leaves_only_whole_files(tmp_path, demo_cache, monkeypatch):
    out = tmp_path / "out"
    result = run_study(small_study(tmp_path, limit=2), out, progress=False)
    real = study_report.write_atomic
    calls = []

    def fills_up(path, data):
        calls.append(path.name)
        if len(calls) == 2:  # changes.csv: half of it would have reached the disk
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(path, data)

    for module in (study_report, report_tables):  # every module the report writes through
        monkeypatch.setattr(module, "write_atomic", fills_up)
    with pytest.raises(UserError, match=r"could not write the study's report .* the disk is full"):
        write_studies((result,), out, figures=False)
    assert sorted(p.name for p in out.iterdir()) == ["results.sqlite", "variants.csv"]
    for module in (study_report, report_tables):
        monkeypatch.setattr(module, "write_atomic", real)
    written = write_studies((result,), out, figures=False)
    assert written["report"].is_file() and (out / "changes.csv").stat().st_size > 0
