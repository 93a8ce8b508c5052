"""The study result store: one SQLite database (WAL mode), written by the driver alone, one transaction per
batch of samples, so a study killed at any moment loses at most the batch in flight and never half of one.

Rows are keyed by (study key, sample, variant): the study key hashes the checkpoint's digest, the code
version and every study setting that changes a result, so a changed checkpoint or setting never reuses old
rows, and writing a row again replaces it (no duplicates).
"""

from __future__ import annotations

import csv
import json
import sqlite3
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from xhgp.errors import UserError

STORE_FORMAT = 1


@dataclass(frozen=True)
class ResultRow:
    """One (sample, variant) of a study; `variant` is "factual" for the sample itself. Metrics are None when
    status is "failed" (then `error` says why)."""

    sample: str
    variant: str
    status: str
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


COLUMNS = tuple(f.name for f in fields(ResultRow))


class ResultStore:
    """Results of studies in one SQLite file."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.db = sqlite3.connect(self.path, timeout=60)
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=NORMAL")
            cols = ", ".join(f"{c} {'TEXT' if c in ('sample', 'variant', 'status', 'error', 'routes') else 'REAL'}"
                             for c in COLUMNS)  # fmt: skip
            self.db.execute(
                f"CREATE TABLE IF NOT EXISTS results (study TEXT, {cols}, PRIMARY KEY (study, sample, variant))"
            )
            self.db.execute(
                "CREATE TABLE IF NOT EXISTS studies (study TEXT PRIMARY KEY, name TEXT, settings TEXT)"
            )
            self.db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            self.db.execute("INSERT OR IGNORE INTO meta VALUES ('format', ?)", (str(STORE_FORMAT),))
            self.db.commit()
            found = self.db.execute("SELECT value FROM meta WHERE key = 'format'").fetchone()[0]
        except sqlite3.DatabaseError as exc:
            raise UserError(f"the study store {self.path} is not a readable SQLite database ({exc}): move it "
                            "away or pass another --out") from None  # fmt: skip
        if found != str(STORE_FORMAT):
            raise UserError(f"the study store {self.path} has format {found}, expected {STORE_FORMAT}")

    def register(self, study: str, name: str, settings: dict) -> None:
        self.db.execute(
            "INSERT OR IGNORE INTO studies VALUES (?, ?, ?)", (study, name, json.dumps(settings, default=str))
        )
        self.db.commit()

    def write(self, study: str, rows: list[ResultRow]) -> None:
        """One transaction: every row of the batch, or none."""
        with self.db:
            self.db.executemany(
                f"INSERT OR REPLACE INTO results VALUES (?, {', '.join('?' * len(COLUMNS))})",
                [(study, *(getattr(r, c) for c in COLUMNS)) for r in rows],
            )

    def done_samples(self, study: str, variants: int) -> set[str]:
        """Samples whose factual row and every variant's row are stored (`variants` = the variant count)."""
        rows = self.db.execute(
            "SELECT sample, COUNT(*) FROM results WHERE study = ? GROUP BY sample", (study,)
        )
        return {sample for sample, n in rows if n >= variants + 1}

    def rows(self, study: str) -> list[ResultRow]:
        cur = self.db.execute(
            f"SELECT {', '.join(COLUMNS)} FROM results WHERE study = ? ORDER BY sample, variant", (study,)
        )
        return [ResultRow(*r) for r in cur]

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
