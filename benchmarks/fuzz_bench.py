"""The long fuzz run of every surface that reads what a user wrote (the test suite runs short ones:
tests/dsl/test_fuzz.py, tests/inference/test_predictor_behaviours.py).

    python benchmarks/fuzz_bench.py [--inputs 12000] [--studies 3000] [--configs 1000] [--names 2000]
                                    [--predictors 1000] [--watch 200] [--full-disk] [--seed 1]

- scenario files, names (too long, a trailing newline, a registry name spelled otherwise) and study files go
  through the path of `xhgp cf check`; training configs through `xhgp train --config`'s loader: each loads,
  is reported with a location, or escapes (another exception, more than 10 s, or - for names - a file that
  compiles although a name in it is wrong);
- predictors: a plain predictor damaged in one or two ways (its output's dtype, shape, count or values, its
  metadata, what it does to its inputs, SystemExit) is loaded and run as `--predictor module:Class` is; it
  predicts, is one PredictorError, or escapes (a traceback, or a changed input);
- watch: mutated scenario files saved one after another into one `xhgp cf run --watch`; every save must be
  answered and the watch must go on;
- full disk (`--full-disk`, needs root to mount a 2 MB tmpfs): `cf run` and `cf study` writing onto it at
  several fill levels; each must exit 0, 1 or 2 without a traceback and leave no temporary file.

Prints the figures of each. Escaped inputs are written to --save (default /tmp/xhgp-fuzz-escapes) so they
can join tests/dsl/fuzz_corpus/.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import dsl.compiler
from tests.dsl.fuzzing import (
    FuzzStats,
    check_config_input,
    check_input,
    check_name_input,
    check_study_input,
    make_config_inputs,
    make_inputs,
    make_name_inputs,
    make_study_inputs,
)

ROOT = Path(__file__).resolve().parents[1]


def file_surfaces(args: argparse.Namespace) -> list[tuple[str, str, str]]:
    provider = dsl.compiler.SceneProvider()
    escaped = []
    for kind, inputs, check in (
        (
            "scenario files",
            make_inputs(args.inputs, args.seed),
            lambda t, d, st: check_input(t, d, provider, st),
        ),
        (
            "names",
            make_name_inputs(args.names, args.seed),
            lambda t, d, st: check_name_input(t, d, provider, st),
        ),
        ("study files", make_study_inputs(args.studies, args.seed), check_study_input),
        ("training configs", make_config_inputs(args.configs, args.seed), check_config_input),
    ):
        if not inputs:
            continue
        stats = FuzzStats()
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            for text in inputs:
                check(text, Path(tmp), stats)
        wall = time.perf_counter() - t0
        print(f"{kind}: {stats.summary()}")
        print(
            f"  wall {wall:.0f} s ({wall / max(stats.inputs, 1) * 1000:.1f} ms per input), seed {args.seed}"
        )
        print(f"  slowest input starts: {stats.slowest_input[:120]!r}")
        escaped += [(kind, text, what) for text, what in stats.escaped]
    return escaped


def predictor_surface(count: int, seed: int) -> list[tuple[str, str, str]]:
    from tests.inference.predictor_fuzzing import (
        PredictorFuzzStats,
        check_predictor_case,
        make_predictor_cases,
    )
    from tests.scene_builders import agent, scene, straight_road
    from xhgp.inference import InferenceInput

    inputs = [InferenceInput(scene(straight_road().lanes, [agent("other", 0.0, 20.0)]))]
    stats = PredictorFuzzStats()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stderr(io.StringIO()):
        for case in make_predictor_cases(count, seed):
            check_predictor_case(case, Path(tmp), inputs, stats)
    print(f"predictors: {stats.summary()}; wall {time.perf_counter() - t0:.0f} s, seed {seed}")
    return [("predictors", damage, what) for damage, what in stats.escaped]


def watch_surface(count: int, seed: int) -> list[tuple[str, str, str]]:
    from runner.single.run import Runner
    from runner.single.watch import watch

    runner = Runner.from_checkpoint(noise_seeds=0, resimulate=False)
    saves = make_inputs(count, seed)
    escaped: list[tuple[str, str, str]] = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "watched.yaml"
        path.write_text((ROOT / "scenarios" / "examples" / "identity_edits.yaml").read_text())

        def changes():
            for text in saves:
                path.write_text(text, encoding="utf-8", errors="surrogatepass")
                yield {path.resolve()}

        out, err = io.StringIO(), io.StringIO()
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                watch([path], Path(tmp) / "out", runner, changes(), figures=False)
        except BaseException as exc:  # the watch died: the escape this surface exists to find
            escaped.append(("watch", path.read_text(errors="replace"), f"{type(exc).__name__}: {exc}"[:200]))
        answered = out.getvalue().count("ran again in")
        internal = err.getvalue().count("internal error")
    runner.close()
    print(
        f"watch: {len(saves)} saves, {answered} answered, {internal} internal errors reported, "
        f"{len(escaped)} ended the watch; wall {time.perf_counter() - t0:.0f} s"
    )
    if answered != len(saves) and not escaped:
        escaped.append(("watch", "", f"{len(saves) - answered} saves were not answered"))
    return escaped


def full_disk_surface() -> list[tuple[str, str, str]]:
    mount = Path(tempfile.mkdtemp(prefix="xhgp-small-fs-"))
    if subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mount)], capture_output=True
    ).returncode:
        print("full disk: skipped (mounting a tmpfs needs root)")
        mount.rmdir()
        return []
    escaped = []
    study = ROOT / "scenarios" / "studies" / "recall-demo.yaml"
    scenario = ROOT / "scenarios" / "paper" / "stopped_vehicle_ahead.yaml"
    cases = 0
    try:
        for fill_kb in (0, 1200, 1500, 1700, 1800, 1900, 1950, 2000):
            for name, argv in (
                ("cf run", ["cf", "run", str(scenario), "--no-resim", "--out", str(mount / "run")]),
                ("cf study", ["cf", "study", str(study), "--out", str(mount / "study"), "--quiet"]),
            ):
                shutil.rmtree(mount / "run", ignore_errors=True)
                shutil.rmtree(mount / "study", ignore_errors=True)
                filler = mount / "filler"
                with contextlib.suppress(OSError):
                    filler.write_bytes(os.urandom(fill_kb * 1024))
                proc = subprocess.run(
                    [sys.executable, "-m", "xhgp.cli", *argv], capture_output=True, text=True
                )
                cases += 1
                leftovers = [str(p) for p in mount.rglob("*") if ".tmp" in p.name]
                if proc.returncode not in (0, 1, 2) or "Traceback" in proc.stderr or leftovers:
                    escaped.append(
                        (
                            name,
                            f"{fill_kb} KiB filled",
                            f"exit {proc.returncode}; {proc.stderr[-300:]} {leftovers}",
                        )
                    )
                filler.unlink(missing_ok=True)
    finally:
        subprocess.run(["umount", str(mount)], check=False)
        mount.rmdir()
    print(f"full disk: {cases} runs at 8 fill levels of a 2 MB tmpfs, {len(escaped)} escaped")
    return escaped


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--inputs", type=int, default=12_000)
    parser.add_argument("--studies", type=int, default=3_000, help="study files, checked as `cf check` does")
    parser.add_argument("--configs", type=int, default=1_000, help="training configs")
    parser.add_argument("--names", type=int, default=2_000, help="scenario files with damaged names")
    parser.add_argument("--predictors", type=int, default=1_000, help="damaged user predictors")
    parser.add_argument("--watch", type=int, default=200, help="saves into one watch")
    parser.add_argument(
        "--full-disk", action="store_true", help="cf run and cf study onto a small full tmpfs"
    )
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--save", type=Path, default=Path(tempfile.gettempdir()) / "xhgp-fuzz-escapes")
    args = parser.parse_args()
    warnings.simplefilter("ignore")  # the devkit's split loader leaves a file open per call; fuzzed numbers
    escaped = file_surfaces(args)
    if args.predictors:
        escaped += predictor_surface(args.predictors, args.seed)
    if args.watch:
        escaped += watch_surface(args.watch, args.seed)
    if args.full_disk:
        escaped += full_disk_surface()
    if escaped:
        args.save.mkdir(parents=True, exist_ok=True)
        for i, (kind, text, what) in enumerate(escaped):
            path = args.save / f"escape-{i:03d}.yaml"
            path.write_text(text, encoding="utf-8", errors="surrogatepass")
            print(f"escaped, {kind} ({what}) -> {path}")
    print(f"total escaped: {len(escaped)}")


if __name__ == "__main__":
    main()
