"""The study result store: one SQLite database (WAL mode), written by the driver alone, one transaction per
batch of samples, so a study killed at any moment loses at most the batch in flight and never half of one.

Rows are keyed by (study key, sample, variant): the study key hashes the checkpoint's digest, the code
version and every study setting that changes a result, so a changed checkpoint or setting never reuses old
rows, and writing a row again replaces it (no duplicates).

The store never hands out a number it cannot vouch for. Every row carries a checksum over its study key
and values (SHA-256 of their canonical JSON), checked whenever it is read. On open the database gets
SQLite's `PRAGMA integrity_check`; a file that fails it is salvaged: each row is read on its own, the rows whose
checksum holds go into a fresh database, the damaged file is kept beside it (`results.sqlite.corrupt-N`),
and what was lost is reported (`StoreIntegrity`), so that the study recomputes exactly those samples.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import json
import math
import os
import sqlite3
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from runner.results import RunStatus, coerce_status
from xhgp.errors import UserError

STORE_FORMAT = 2  # 2: every row has a checksum
TEXT_COLUMNS = ("sample", "variant", "status", "error", "routes")


@dataclass(frozen=True, kw_only=True)
class ResultRow:
    """One (sample, variant) of a study; `variant` is "factual" for the sample itself. Metrics are None when
    status is "failed" (then `error` says why)."""

    sample: str
    variant: str
    status: RunStatus
    error: str | None = None
    minADE_5: float | None = None  # the devkit's metric names
    minADE_10: float | None = None
    MissRate_5: float | None = None
    MissRate_10: float | None = None
    minFDE_1: float | None = None
    OffRoadRate: float | None = None
    bc_loss: float | None = None
    mean_speed_3s: float | None = None
    mean_speed_6s: float | None = None
    route_change: float | None = None
    end_lane_change: float | None = None
    mass_moved: float | None = None
    stop: float | None = None
    routes: str | None = None  # JSON: the most probable routes {"a>b": p}
    seconds: float | None = None

    def __post_init__(self) -> None:
        coerce_status(self, "status", RunStatus)


COLUMNS = tuple(f.name for f in fields(ResultRow))


@dataclass
class StoreIntegrity:
    """What the store found wrong and did about it (empty when all was well).

    salvaged_from: the damaged file kept aside after a failed integrity check; unreadable: rows of that file
    SQLite could not read; dropped: (sample, variant) pairs whose checksum failed, removed so that the study
    computes them again; check: SQLite's integrity-check message."""

    check: str = "ok"
    salvaged_from: Path | None = None
    kept: int = 0
    unreadable: int = 0
    dropped: list[tuple[str, str]] = field(default_factory=list)
    missing: list[tuple[str, str]] = field(default_factory=list)
    foreign: list[tuple[str, str]] = field(default_factory=list)

    @property
    def clean(self) -> bool:
        return (
            self.salvaged_from is None
            and not self.dropped
            and not self.unreadable
            and not self.missing
            and not self.foreign
        )

    def lines(self) -> list[str]:
        """Plain sentences for the report and the terminal."""
        out = []
        if self.salvaged_from is not None:
            check = " ".join(self.check.split())[:160]
            out.append(
                f"the store failed SQLite's integrity check ({check}); its {self.kept} verified rows "
                f"were kept in a fresh database, {self.unreadable} unreadable rows lost, and the damaged "
                f"file moved to {self.salvaged_from.name}"
            )
        for pairs, what in (
            (self.dropped, "stored rows failed their checksum and were recomputed"),
            (self.missing, "rows were missing from partly stored samples and were recomputed"),
            (self.foreign, "stored rows name variants this study does not have and were ignored"),
        ):
            if pairs:
                shown = ", ".join(f"{s}/{v}" for s, v in pairs[:5])
                more = f" and {len(pairs) - 5} more" if len(pairs) > 5 else ""
                out.append(f"{len(pairs)} {what}: {shown}{more}")
        return out


def row_checksum(study: str, values: tuple) -> str:
    """SHA-256 (hex) of the study key and a row's values, as canonical JSON (floats by their shortest repr)."""
    blob = json.dumps([study, *values], separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()


def _stored(column: str, value: object) -> object:
    """A value as SQLite gives it back: floats for metrics (NaN is stored as NULL, -0.0 as 0.0)."""
    if column in TEXT_COLUMNS or value is None:
        return value
    value = float(value)
    return None if math.isnan(value) else value + 0.0


READ = ("rowid", "study", *COLUMNS, "checksum")
REQUIRED_TEXT = frozenset({"study", "sample", "variant", "status", "checksum"})
SELECT = f"SELECT {', '.join(READ)} FROM results NOT INDEXED"  # every value from the table itself, never
# an index's copy of it: a damaged table record must be seen


def _decoded(raw: tuple) -> tuple | None:
    """A row read with text as bytes, as Python values (rowid first); None when a value has the wrong type
    or is not UTF-8 - damage that SQLite itself does not notice."""
    values = [raw[0]]
    for column, value in zip(READ[1:], raw[1:], strict=True):
        if value is None:
            if column in REQUIRED_TEXT:
                return None
            values.append(None)
        elif column in TEXT_COLUMNS or column in REQUIRED_TEXT:
            if not isinstance(value, bytes):
                return None
            try:
                values.append(value.decode("utf-8"))
            except UnicodeDecodeError:
                return None
        elif isinstance(value, float):
            values.append(value)
        else:
            return None
    return tuple(values)


def _verified(raw: tuple) -> tuple[str, ResultRow] | None:
    """(study key, row) when the row decodes and its checksum holds, else None."""
    decoded = _decoded(raw)
    if decoded is None:
        return None
    _, study, *values, checksum = decoded
    if checksum != row_checksum(study, tuple(values)):
        return None
    try:
        return study, ResultRow(**dict(zip(COLUMNS, values, strict=True)))
    except ValueError:  # a status this code does not know (a row of another version): not vouched for
        return None


def _identity(raw: tuple) -> tuple[str, str]:
    """A damaged row's (sample, variant), as far as it can be read."""

    def text(v: object) -> str:
        decoded = v.decode("utf-8", "replace") if isinstance(v, bytes) else str(v)
        return "".join(c if c.isprintable() else "?" for c in decoded)[:80]

    return text(raw[2]), text(raw[3])


class ResultStore:
    """Results of studies in one SQLite file (see the module docstring for the integrity checks)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.integrity = StoreIntegrity()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        existed = self.path.exists()
        if existed and not self.path.is_file():
            raise UserError(f"the study store {self.path} is not a file: move it away or pass another --out")
        companions = [Path(f"{self.path}{suffix}") for suffix in ("-wal", "-shm")]
        before = {c for c in companions if c.exists()}
        try:
            check = self._integrity_check() if existed and self.path.stat().st_size > 0 else "ok"
            self.db = self._salvaged(check) if check != "ok" else self._open()
        except UserError:  # a refused store is left as it was found: no -wal / -shm of ours beside it
            for c in companions:
                if c not in before:
                    c.unlink(missing_ok=True)
            raise

    def _connect(self) -> sqlite3.Connection:
        db = sqlite3.connect(self.path, timeout=60)
        db.text_factory = bytes  # text is decoded and checked by this class: a damaged byte is a bad row
        return db

    def _unreadable(self, exc: Exception) -> UserError:
        if _disk_problem(exc):
            return self._disk_error(exc, "open")
        return UserError(
            f"the study store {self.path} is not a readable SQLite database ({exc}): nothing in it "
            "can be vouched for; move it away (or delete it) and run the study again, or pass "
            "another --out"
        )

    def _integrity_check(self) -> str:
        try:
            db = self._connect()
            try:
                rows = db.execute("PRAGMA integrity_check").fetchall()
            finally:
                db.close()
        except sqlite3.DatabaseError as exc:
            return str(exc)
        text = "; ".join(
            r[0].decode("utf-8", "replace") if isinstance(r[0], bytes) else str(r[0]) for r in rows
        )
        return "ok" if text == "ok" else text

    def _open(self) -> sqlite3.Connection:
        try:
            db = self._connect()
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("PRAGMA synchronous=NORMAL")
            cols = ", ".join(f"{c} {'TEXT' if c in TEXT_COLUMNS else 'REAL'}" for c in COLUMNS)
            db.execute(
                f"CREATE TABLE IF NOT EXISTS results (study TEXT, {cols}, checksum TEXT, "
                "PRIMARY KEY (study, sample, variant))"
            )
            db.execute(
                "CREATE TABLE IF NOT EXISTS studies (study TEXT PRIMARY KEY, name TEXT, settings TEXT)"
            )
            db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            db.execute("INSERT OR IGNORE INTO meta VALUES ('format', ?)", (str(STORE_FORMAT),))
            db.commit()
            found = db.execute("SELECT value FROM meta WHERE key = 'format'").fetchone()[0]
        except sqlite3.DatabaseError as exc:
            raise self._unreadable(exc) from None
        found = found.decode("utf-8", "replace") if isinstance(found, bytes) else str(found)
        if found != str(STORE_FORMAT):
            db.close()
            raise UserError(
                f"the study store {self.path} has format {found}, expected {STORE_FORMAT} (format 1 "
                "stores have no row checksums, so their rows cannot be vouched for): move it away "
                "or pass another --out, and the study is computed again"
            )
        return db

    def _salvaged(self, check: str) -> sqlite3.Connection:
        """Copy every verified row of a damaged database into a fresh one; returns the fresh one, open."""
        try:
            old = self._connect()
            top = old.execute("SELECT MAX(rowid) FROM results").fetchone()[0] or 0
            studies = old.execute("SELECT study, name, settings FROM studies").fetchall()
        except sqlite3.DatabaseError as exc:
            raise self._unreadable(exc) from None
        good, unreadable, dropped = [], 0, []
        for rowid in range(1, int(top) + 1):
            try:
                raw = old.execute(f"{SELECT} WHERE rowid = ?", (rowid,)).fetchone()
            except sqlite3.DatabaseError:
                unreadable += 1
                continue
            if raw is None:
                continue  # a replaced row's old rowid
            verified = _verified(raw)
            if verified is None:
                dropped.append(_identity(raw))
            else:
                good.append(verified)
        old.close()
        aside = self._aside()
        for suffix in ("", "-wal", "-shm"):
            src = Path(f"{self.path}{suffix}")
            if src.exists():
                os.replace(src, Path(f"{aside}{suffix}"))
        self.integrity = StoreIntegrity(check, aside, len(good), unreadable, self.integrity.dropped + dropped)
        self.db = self._open()
        with self.db:
            self.db.executemany(
                "INSERT OR IGNORE INTO studies VALUES (?, ?, ?)",
                [tuple(_text(v) for v in s) for s in studies if all(isinstance(v, bytes) for v in s)],
            )
        for study in {s for s, _ in good}:
            self.write(study, [r for s, r in good if s == study])
        return self.db

    def _aside(self) -> Path:
        n = 1
        while Path(f"{self.path}.corrupt-{n}").exists():
            n += 1
        return Path(f"{self.path}.corrupt-{n}")

    def _disk_error(self, exc: Exception, doing: str) -> UserError:
        kept = (
            "nothing was computed"
            if doing == "open"
            else "the batch was rolled back and every row stored before it is kept"
        )
        return UserError(
            f"could not {doing} the study store {self.path}: {exc} (SQLite: the disk is full, or an I/O "
            f"error); {kept} - free space (or pass another --out) and run the study again: nothing "
            "stored is computed twice"
        )

    @contextlib.contextmanager
    def _transaction(self) -> Iterator[None]:
        """One transaction: committed whole, or rolled back (a full disk: one UserError saying so)."""
        try:
            with self.db:
                yield
        except sqlite3.DatabaseError as exc:
            if _disk_problem(exc):
                raise self._disk_error(exc, "write to") from None
            raise

    def register(self, study: str, name: str, settings: dict) -> None:
        with self._transaction():
            self.db.execute(
                "INSERT OR IGNORE INTO studies VALUES (?, ?, ?)",
                (study, name, json.dumps(settings, default=str)),
            )

    def write(self, study: str, rows: list[ResultRow]) -> None:
        """One transaction: every row of the batch, or none (a full disk: none, and one UserError)."""
        records = []
        for r in rows:
            values = tuple(_stored(c, getattr(r, c)) for c in COLUMNS)
            records.append((study, *values, row_checksum(study, values)))
        with self._transaction():
            self.db.executemany(
                f"INSERT OR REPLACE INTO results VALUES (?, {', '.join('?' * len(COLUMNS))}, ?)", records
            )

    def verify(self, study: str) -> list[tuple[str, str]]:
        """Check every row of a study; rows that fail are deleted (the study computes them again) and
        returned as (sample, variant), also recorded in `integrity.dropped`. Damage SQLite meets on the way
        (an index that no longer matches its table) turns into a salvage of the whole file."""
        try:
            bad = [
                raw
                for raw in self.db.execute(f"{SELECT} WHERE study = ?", (study,))
                if _verified(raw) is None
            ]
            if bad:
                with self.db:
                    self.db.executemany("DELETE FROM results WHERE rowid = ?", [(raw[0],) for raw in bad])
        except sqlite3.DatabaseError as exc:
            self.db.close()
            self.db = self._salvaged(str(exc))
            return self.verify(study) or self.integrity.dropped
        found = [_identity(raw) for raw in bad]
        self.integrity.dropped += found
        return found

    def done_samples(self, study: str, variants: list[str], samples: set[str] | None = None) -> set[str]:
        """Samples holding a row for every one of `variants` (the factual included); call `verify` first, so
        that every row counted is one that holds (the study driver does). With `samples` (those the study
        wants), each missing row of a partly stored sample and each row under a variant id the study does
        not have is recorded in `integrity` (`missing`, `foreign`)."""
        wanted = set(variants)
        stored: dict[str, set[str]] = {}
        for sample, variant in self.db.execute(
            "SELECT sample, variant FROM results NOT INDEXED WHERE study = ?", (study,)
        ):
            stored.setdefault(_text(sample), set()).add(_text(variant))
        if samples is not None:
            for sample in sorted(set(stored) & samples):
                have = stored[sample]
                self.integrity.missing += [(sample, v) for v in variants if v not in have]
                self.integrity.foreign += [(sample, v) for v in sorted(have - wanted)]
        return {sample for sample, have in stored.items() if wanted <= have}

    def rows(self, study: str) -> list[ResultRow]:
        """Every verified row of a study, by sample and variant; a row that fails its check raises (call
        `verify` first: the study driver does)."""
        out = []
        for raw in self.db.execute(f"{SELECT} WHERE study = ? ORDER BY sample, variant", (study,)):
            verified = _verified(raw)
            if verified is None:
                sample, variant = _identity(raw)
                raise UserError(
                    f"the study store {self.path}: the row {sample}/{variant} fails its checksum; "
                    "run the study again to recompute it"
                )
            out.append(verified[1])
        return out

    def registered(self) -> dict[str, dict]:
        """{study key: its registration}: the study's name and settings, with the predictor behind the key
        where the study registered it (a store of an older format lacks it)."""
        return {
            _text(key): {"name": _text(name), **json.loads(settings)}
            for key, name, settings in self.db.execute("SELECT study, name, settings FROM studies")
        }

    def count(self, study: str) -> int:
        return self.db.execute("SELECT COUNT(*) FROM results WHERE study = ?", (study,)).fetchone()[0]

    def export(self, study: str, directory: Path) -> list[Path]:
        """results.csv and results.parquet (for pandas / DuckDB) of one study."""
        rows = self.rows(study)
        directory.mkdir(parents=True, exist_ok=True)
        csv_path = directory / "results.csv"
        with open(csv_path, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(COLUMNS))
            writer.writeheader()
            writer.writerows(asdict(r) for r in rows)
        written = [csv_path]
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            return written  # the `dist` extra is not installed: CSV only
        table = pa.table({c: [getattr(r, c) for r in rows] for c in COLUMNS})
        pq.write_table(table, directory / "results.parquet")
        return [*written, directory / "results.parquet"]

    def close(self) -> None:
        self.db.close()


_DISK_CODES = (8, 10, 13, 14)  # SQLITE_READONLY, SQLITE_IOERR, SQLITE_FULL, SQLITE_CANTOPEN (primary codes)


def _disk_problem(exc: Exception) -> bool:
    """Whether an SQLite error is the disk's (full, read-only, failing), not the database file's content."""
    code = getattr(exc, "sqlite_errorcode", None)
    return code is not None and code & 0xFF in _DISK_CODES


def _text(value: bytes) -> str:
    return value.decode("utf-8", "replace")
