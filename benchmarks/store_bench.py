"""What the study store's integrity checks cost, on a store the size of a large study.

    python benchmarks/store_bench.py [--samples 12000] [--variants 9]

Builds a store of samples x variants rows (108,000 by default, about the paper's Table 3 on a full nuScenes
val split), then times, with the same rows in the same run:
- the baseline: reading every row with a plain SELECT (no checks);
- SQLite's `PRAGMA quick_check` and `PRAGMA integrity_check` (the store runs the latter on open);
- opening the store, `verify` (every row's checksum) and `rows` (read and check);
- writing every row (checksums included) against a plain executemany of the same values;
- the salvage of a copy with 8 KiB of random bytes written into its middle.
"""

from __future__ import annotations

import argparse
import random
import shutil
import sqlite3
import sys
import tempfile
from pathlib import Path

from timing import timed  # benchmarks/timing.py

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from runner.studies.store import COLUMNS, ResultStore
from tests.runner.studies.test_store_integrity import KEY, VARIANTS, made_rows


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--samples", type=int, default=12_000)
    parser.add_argument("--variants", type=int, default=len(VARIANTS))
    args = parser.parse_args()
    rows = made_rows(args.samples, args.variants)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "results.sqlite"
        store = ResultStore(path)
        write_s = timed(lambda: store.write(KEY, rows), 1)
        store.close()
        plain = sqlite3.connect(Path(tmp) / "plain.sqlite")
        plain.execute(
            f"CREATE TABLE results (study TEXT, {', '.join(COLUMNS)}, PRIMARY KEY (study, sample, variant))"
        )
        values = [(KEY, *(getattr(r, c) for c in COLUMNS)) for r in rows]
        plain_write_s = timed(
            lambda: (
                plain.executemany(
                    f"INSERT OR REPLACE INTO results VALUES ({', '.join('?' * (len(COLUMNS) + 1))})", values
                ),
                plain.commit(),
            ),
            1,
        )
        plain.close()
        size_mb = path.stat().st_size / 1e6
        db = sqlite3.connect(path)
        baseline = timed(lambda: db.execute("SELECT * FROM results WHERE study = ?", (KEY,)).fetchall(), 3)
        quick = timed(lambda: db.execute("PRAGMA quick_check").fetchall(), 3)
        integrity = timed(lambda: db.execute("PRAGMA integrity_check").fetchall(), 3)
        db.close()
        opened = ResultStore(path)
        open_s = timed(lambda: ResultStore(path).close(), 3)
        verify_s = timed(lambda: opened.verify(KEY), 3)
        rows_s = timed(lambda: opened.rows(KEY), 3)
        opened.close()
        damaged = Path(tmp) / "damaged" / "results.sqlite"
        damaged.parent.mkdir()
        shutil.copy(path, damaged)
        data = damaged.read_bytes()
        third = len(data) // 3
        damaged.write_bytes(data[:third] + random.Random(2).randbytes(8192) + data[third + 8192 :])
        holder: list[ResultStore] = []
        salvage_s = timed(lambda: holder.append(ResultStore(damaged)), 1)
        integrity_found = holder[0].integrity
        holder[0].close()

    def line(name: str, seconds: float) -> str:
        return f"| {name} | {seconds:.3f} | {seconds / baseline:.1f} |"

    print(f"{len(rows)} rows ({args.samples} samples x {args.variants}), {size_mb:.1f} MB\n")
    print("| step | seconds | x plain SELECT of every row |")
    print("|---|---|---|")
    for name, seconds in [
        ("plain SELECT of every row (baseline)", baseline),
        ("PRAGMA quick_check", quick),
        ("PRAGMA integrity_check", integrity),
        ("open (integrity_check included)", open_s),
        ("verify (every checksum)", verify_s),
        ("rows (read + check)", rows_s),
        ("write every row with checksums", write_s),
        ("plain executemany of the same rows", plain_write_s),
        ("open a damaged copy (salvage)", salvage_s),
    ]:
        print(line(name, seconds))
    print(
        f"\nsalvage: kept {integrity_found.kept}, unreadable {integrity_found.unreadable}, "
        f"failed checksum {len(integrity_found.dropped)}"
    )


if __name__ == "__main__":
    main()
