"""The study store never reports a number it cannot vouch for: damaged rows are found (SQLite's integrity check,
a checksum per row), kept apart from the good ones and computed again; one study per output folder at a
time; `--commit-every` is honoured."""

from __future__ import annotations

import dataclasses
import json
import random
import sqlite3
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

from runner.output_folder import LOCK_NAME
from runner.results import RunStatus
from runner.studies.report import write_study
from runner.studies.store import COLUMNS, ResultRow, ResultStore, row_checksum
from runner.studies.study import run_study
from tests.runner.studies.test_study import small_study, values
from xhgp.errors import UserError

KEY = "study-key"
VARIANTS = ["factual", *(f"lanes/v{j}" for j in range(1, 9))]


def made_rows(samples: int = 100, variants: int = 9) -> list[ResultRow]:
    """Rows shaped as a study's, with distinct values (900 by default, as in the issue's store)."""
    rng = random.Random(0)
    return [
        ResultRow(
            **dict(
                zip(
                    COLUMNS,
                    (
                        f"{i:04d}{'ab' * 16}_{'cd' * 16}",
                        VARIANTS[j],
                        "ok",
                        None,
                        *[rng.uniform(0.1, 12.0) for _ in range(13)],
                        json.dumps({f"a{j}>b": rng.random()}),
                        rng.random(),
                    ),
                    strict=True,
                )
            )
        )
        for i in range(samples)
        for j in range(variants)
    ]


def stored(path: Path, rows: list[ResultRow]) -> dict:
    store = ResultStore(path)
    store.write(KEY, rows)
    store.close()
    return {(r.sample, r.variant): r for r in rows}


def reopened(path: Path) -> tuple[ResultStore, list[ResultRow]]:
    store = ResultStore(path)
    store.verify(KEY)
    return store, store.rows(KEY)


def test_rows_round_trip_with_their_checksums_nan_and_signed_zero_included(tmp_path):
    rows = [
        ResultRow(
            sample="s",
            variant="factual",
            status="ok",
            minADE_5=float("nan"),
            minADE_10=-0.0,
            MissRate_5=1,
            minFDE_1=float("inf"),
        ),
        ResultRow(sample="s", variant="a/b", status="failed", error="no bicycle é漢字"),
    ]
    stored(tmp_path / "r.sqlite", rows)
    store, back = reopened(tmp_path / "r.sqlite")
    assert store.integrity.clean
    assert back[1].minADE_5 is None and back[1].minADE_10 == 0.0 and back[1].MissRate_5 == 1.0
    assert back[1].minFDE_1 == float("inf") and back[0].error == "no bicycle é漢字"


def _overwrite(path: Path, needle: bytes, replacement: bytes) -> None:
    data = path.read_bytes()
    at = data.index(needle)
    path.write_bytes(data[:at] + replacement + data[at + len(replacement) :])


ROW_DAMAGE = {
    # the bytes of one REAL: what a 1-byte truncation did to a minADE_5 in the store
    "a changed value": lambda r: (struct.pack(">d", r.minADE_5), struct.pack(">d", 11.5)),
    # 70 bytes written into the file landed in a routes JSON
    "bytes written into a text": lambda r: (r.routes.encode(), b'{"a1>b": 0.999}'),
    # the table's record, not the index's: the index keeps its own copy of the sample
    "a byte that is not UTF-8": lambda r: (f"{r.sample}{r.variant}ok".encode(), b"\xff\xfe"),
}


@pytest.mark.parametrize("damage", sorted(ROW_DAMAGE))
def test_a_damaged_row_fails_its_check_is_dropped_and_the_rest_is_served(tmp_path, damage):
    path = tmp_path / "r.sqlite"
    rows = made_rows(10, 3)
    reference = stored(path, rows)
    victim = rows[7]
    _overwrite(path, *ROW_DAMAGE[damage](victim))
    store, back = reopened(path)
    ((sample, variant),) = store.integrity.dropped
    assert variant == victim.variant and sample == (
        victim.sample if damage != "a byte that is not UTF-8" else "\ufffd\ufffd" + victim.sample[2:]
    )
    assert all(reference[(r.sample, r.variant)] == r for r in back) and len(back) == len(rows) - 1
    assert any("failed their checksum and were recomputed" in line for line in store.integrity.lines())


def test_a_row_with_a_status_this_code_does_not_know_is_dropped_not_a_crash(tmp_path):
    """A row whose checksum holds but whose status is not one of RunStatus (written by another version):
    not vouched for, so dropped and recomputed like a damaged one."""
    path = tmp_path / "r.sqlite"
    rows = made_rows(4, 2)
    stored(path, rows)
    victim = rows[3]
    db = sqlite3.connect(path)
    where = "WHERE sample = ? AND variant = ?"
    values = list(
        db.execute(
            f"SELECT {', '.join(COLUMNS)} FROM results {where}", (victim.sample, victim.variant)
        ).fetchone()
    )
    values[COLUMNS.index("status")] = "skipped"
    db.execute(
        f"UPDATE results SET status = 'skipped', checksum = ? {where}",
        (row_checksum(KEY, tuple(values)), victim.sample, victim.variant),
    )
    db.commit()
    db.close()
    store, back = reopened(path)
    assert store.integrity.dropped == [(victim.sample, victim.variant)]
    assert len(back) == len(rows) - 1 and all(r.status == RunStatus.OK for r in back)


CORRUPTIONS = {
    "truncated by 1 byte": lambda b: b[:-1],
    "70 bytes written into the file": lambda b: (
        b[: len(b) // 2] + random.Random(1).randbytes(70) + b[len(b) // 2 + 70 :]
    ),
    "8 KiB random bytes in the middle": lambda b: (
        b[: len(b) // 3] + random.Random(2).randbytes(8192) + b[len(b) // 3 + 8192 :]
    ),
}


@pytest.mark.parametrize("corruption", sorted(CORRUPTIONS))
def test_a_damaged_store_keeps_its_verified_rows_and_says_what_it_lost(tmp_path, corruption):
    path = tmp_path / "results.sqlite"
    reference = stored(path, made_rows())
    path.write_bytes(CORRUPTIONS[corruption](path.read_bytes()))
    store, back = reopened(path)
    integrity = store.integrity
    assert not integrity.clean, "the damage went unnoticed"
    assert all(reference[(r.sample, r.variant)] == r for r in back)  # nothing that is served is wrong
    assert len(back) <= len(reference)
    served = {(r.sample, r.variant) for r in back}
    whole = {sample for sample in {s for s, _ in reference} if all((sample, v) in served for v in VARIANTS)}
    assert store.done_samples(KEY, VARIANTS) == whole  # a sample missing any row is computed again
    if integrity.salvaged_from is not None:  # the damaged file is kept beside the fresh one
        assert (
            integrity.salvaged_from.is_file() and integrity.salvaged_from.name == "results.sqlite.corrupt-1"
        )
        assert integrity.kept == len(back)
    assert integrity.lines() and all("\n" not in line for line in integrity.lines())
    store.close()
    again, back_again = reopened(path)  # the fresh store is whole
    assert again.integrity.clean and len(back_again) == len(back)


@pytest.mark.parametrize("corruption", ["truncated to half", "header overwritten"])
def test_a_store_with_nothing_to_vouch_for_is_one_clear_error(tmp_path, corruption):
    path = tmp_path / "results.sqlite"
    stored(path, made_rows())
    data = path.read_bytes()
    path.write_bytes(
        data[: len(data) // 2] if corruption == "truncated to half" else b"\0" * 100 + data[100:]
    )
    with pytest.raises(UserError, match=r"not a readable SQLite database.*move it away"):
        ResultStore(path)


def test_a_store_of_the_format_without_checksums_is_refused(tmp_path):
    path = tmp_path / "results.sqlite"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT)")
    db.execute("INSERT INTO meta VALUES ('format', '1')")
    db.commit()
    db.close()
    with pytest.raises(UserError, match="format 1 stores have no row checksums"):
        ResultStore(path)


def test_a_study_recomputes_the_damaged_row_and_its_report_says_so(tmp_path, demo_cache):
    study = small_study(tmp_path, limit=3, every=40, name="damaged")
    out = tmp_path / "out"
    reference = run_study(study, out, progress=False)
    victim = next(r for r in reference.rows if r.status == "ok" and r.variant != "factual")
    db = sqlite3.connect(out / "results.sqlite")
    db.execute(
        "UPDATE results SET minADE_5 = 11.5 WHERE sample = ? AND variant = ?", (victim.sample, victim.variant)
    )
    db.commit()  # a change behind the store's back, as damage is
    db.close()
    again = run_study(study, out, progress=False)
    assert again.integrity.dropped == [(victim.sample, victim.variant)]
    assert again.evaluated == 1 and values(again.rows) == values(reference.rows)
    report = write_study(again, out, figures=False)["report"].read_text()
    assert "## Store integrity" in report and victim.sample in report
    assert run_study(study, out, progress=False).integrity.clean  # recomputed and whole again


def test_a_missing_row_and_a_row_of_a_variant_the_study_lacks_are_found_and_reported(tmp_path, demo_cache):
    study = small_study(tmp_path, limit=3, every=40, name="holes")
    out = tmp_path / "out"
    reference = run_study(study, out, progress=False)
    victim = next(r for r in reference.rows if r.variant != "factual")
    other = next(r for r in reference.rows if r.sample != victim.sample and r.variant == victim.variant)
    db = sqlite3.connect(out / "results.sqlite")
    db.execute("DELETE FROM results WHERE sample = ? AND variant = ?", (victim.sample, victim.variant))
    db.execute("DELETE FROM results WHERE sample = ? AND variant = ?", (other.sample, other.variant))
    db.commit()
    db.close()
    store = ResultStore(out / "results.sqlite")  # a checksum-valid row under a variant id not in the study
    store.write(reference.key, [dataclasses.replace(other, variant="lanes/not-a-variant")])
    store.close()
    again = run_study(study, out, progress=False)
    assert sorted(again.integrity.missing) == sorted(
        [(victim.sample, victim.variant), (other.sample, other.variant)]
    )
    assert again.integrity.foreign == [(other.sample, "lanes/not-a-variant")]
    assert again.evaluated == 2 and values(again.rows) == values(
        reference.rows
    )  # the stray row is not served
    lines = " ".join(again.integrity.lines())
    assert "2 rows were missing" in lines and "1 stored rows name variants this study does not have" in lines


def test_a_full_store_rolls_the_batch_back_keeps_what_it_had_and_says_so(tmp_path):
    path = tmp_path / "results.sqlite"
    rows = made_rows(samples=40)
    store = ResultStore(path)
    store.write(KEY, rows[:9])
    pages = store.db.execute("PRAGMA page_count").fetchone()[0]
    store.db.execute(f"PRAGMA max_page_count = {pages + 1}")  # SQLite's own SQLITE_FULL, as a full disk gives
    with pytest.raises(UserError, match=r"database or disk is full.*rolled back and every row stored before"):
        store.write(KEY, rows[9:])
    assert store.count(KEY) == 9
    store.close()
    again, back = reopened(path)
    assert again.integrity.clean and len(back) == 9


def test_a_refused_store_is_left_without_companions_of_ours(tmp_path):
    path = tmp_path / "results.sqlite"
    stored(path, made_rows())
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(UserError, match="not a readable SQLite database"):
        ResultStore(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.sqlite"]


def test_commit_every_sets_the_rows_per_transaction(tmp_path, demo_cache, monkeypatch):
    study = small_study(tmp_path, limit=4, every=30, name="commits")
    monkeypatch.setattr(
        "runner.studies.study.WRITE_EVERY_S", 1e9
    )  # no time-based write: a slow machine writes sooner
    batches: list[int] = []
    original = ResultStore.write
    monkeypatch.setattr(
        ResultStore,
        "write",
        lambda self, key, rows: (batches.append(len(rows)), original(self, key, rows))[1],
    )
    run_study(study, tmp_path / "out", progress=False, commit_every=1)
    assert batches[:4] == [4, 4, 4, 4] and sum(batches) == 16  # one sample (factual + 3 variants) each
    batches.clear()
    run_study(study, tmp_path / "out2", progress=False, commit_every=2)
    assert batches[:2] == [8, 8] and sum(batches) == 16


def test_a_second_study_on_the_same_folder_waits_for_the_first_and_reuses_its_rows(
    tmp_path, demo_cache, capfd
):
    study = small_study(tmp_path, limit=3, every=40, name="twice")
    out = tmp_path / "out"
    env = {"XHGP_CACHE": str(demo_cache), "PATH": "/usr/bin:/bin"}
    cmd = [
        sys.executable,
        "-m",
        "xhgp.cli",
        "cf",
        "study",
        str(study),
        "--out",
        str(out),
        "--quiet",
        "--no-figures",
    ]
    first = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and first.poll() is None:
        lock = out / LOCK_NAME
        if lock.is_file() and f"pid {first.pid}" in lock.read_text():
            break
        time.sleep(0.05)
    assert first.poll() is None, first.communicate()[1]
    second = run_study(study, out, progress=False)
    _, first_err = first.communicate(timeout=120)
    assert first.returncode == 0, first_err
    assert second.evaluated == 0 and second.reused == 3  # nothing computed twice
    assert f"xhgp cf study (pid {first.pid}) is working here; waiting" in capfd.readouterr().err
