"""`xhgp cf run --watch FILES`: keep the predictors, the datasets, the scene cache and the re-simulation
worker warm, and run a file again each time it is saved.

After the first run of every file, each saved file (a watched file, or a file one of them `extends`) is
compiled and run again with the same `Runner`, its report and figures rewritten and its summary printed. A
file saved with an error prints the located error and the watch goes on. File events come from
`watchfiles` (Rust `notify`: inotify on Linux, with a debounce, so an editor's save-by-rename is one
change). Ctrl-C ends the watch.
"""

from __future__ import annotations

import sys
import time
import traceback
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from runner.single.outputs import add_figures
from runner.single.run import Runner
from runner.single.run_files import run_files
from xhgp.errors import UserError
from xhgp.problems import ScenarioError

if TYPE_CHECKING:
    import threading
    from typing import TextIO


def extended_files(path: Path) -> set[Path]:
    """The files a scenario file builds on through `extends` (resolved paths; missing ones left out)."""
    import yaml

    out: set[Path] = set()
    current = path.resolve()
    while current not in out and len(out) < 16:
        try:  # whatever a half-saved file holds: its run reports the located problem
            data = yaml.safe_load(current.read_bytes()[:1_000_000]) or {}
            parent = data.get("extends") if isinstance(data, dict) else None
            if not isinstance(parent, str):
                break
            current = (current.parent / parent).resolve()
            if not current.is_file():
                break
        except (OSError, ValueError, RecursionError, yaml.YAMLError):
            break
        out.add(current)
    return out


def file_changes(files: list[Path], stop_event: threading.Event | None = None) -> Iterator[set[Path]]:
    """Sets of changed paths (resolved) among `files` and what they extend, from watchfiles."""
    import watchfiles

    def watched() -> set[Path]:
        out = {f.resolve() for f in files}
        for f in files:
            out |= extended_files(f)
        return out

    folders = sorted({str(p.parent) for p in watched()})
    for changes in watchfiles.watch(*folders, stop_event=stop_event, raise_interrupt=False):
        wanted = watched()
        changed = {Path(p).resolve() for _, p in changes} & wanted
        if changed:
            yield changed


def watch(
    files: list[Path],
    out: Path,
    runner: Runner,
    changes: Iterable[set[Path]],
    fmt: str = "text",
    figures: bool = True,
) -> int:
    """Run every file, then each file again when it (or a file it extends) changes; returns the last run's
    exit status (0 when every watched file last passed). Summaries go to stdout, errors to stderr."""
    stream = sys.stdout
    status: dict[Path, int] = {}
    for f in files:
        status[f.resolve()] = _run_one(f, out, runner, fmt, figures, stream)
    print(
        f"watching {len(files)} file(s); save one to run it again (Ctrl-C to stop)", file=stream, flush=True
    )
    for changed in changes:
        for f in files:
            if f.resolve() in changed or extended_files(f) & changed:
                start = time.perf_counter()
                status[f.resolve()] = _run_one(f, out, runner, fmt, figures, stream)
                print(
                    f"[{time.strftime('%H:%M:%S')}] {f}: ran again in {time.perf_counter() - start:.2f} s",
                    file=stream,
                    flush=True,
                )
    return max(status.values(), default=0)


def _run_one(path: Path, out: Path, runner: Runner, fmt: str, figures: bool, stream: TextIO) -> int:
    """One file's run: the report and the summary first, then the figures (the slow part: about 0.3-1.4 s a
    PNG), so a save's numbers show as soon as they exist. A file with errors prints them and gives 2."""
    written: list = []
    try:
        status = run_files([path], out, runner=runner, fmt=fmt, figures=False, written_to=written)
    except (ScenarioError, UserError) as exc:
        print(f"{path}: {exc}; still watching", file=sys.stderr, flush=True)
        return 2
    except Exception:  # a bug must not end a long watch: say so, with the traceback to report
        print(
            f"{path}: internal error (a bug in xhgp, please report it with the traceback below); still "
            f"watching\n{traceback.format_exc()}",
            file=sys.stderr,
            flush=True,
        )
        return 3
    if figures:
        start = time.perf_counter()
        try:
            count = sum(len(add_figures(result, target)) for result, target in written)
        except UserError as exc:
            print(f"{path}: {exc}; still watching", file=sys.stderr, flush=True)
            return 2
        print(f"  wrote {count} figure(s) in {time.perf_counter() - start:.2f} s", file=stream, flush=True)
    return status
