"""The long fuzz run of scenario files and study files (the test suite runs a short one:
tests/dsl/test_fuzz.py).

    python benchmarks/fuzz_bench.py [--inputs 12000] [--studies 3000] [--seed 1]

Each input goes through the path of `xhgp cf check`; it compiles, is reported with a location, or escapes
(another exception, or more than 10 s). Prints the figures: inputs, compiled, reported, escaped, the slowest
input's time, and the process's peak memory. Escaped inputs are written to --save (default
/tmp/xhgp-fuzz-escapes) so they can join tests/dsl/fuzz_corpus/.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import dsl.compiler
from tests.dsl.fuzzing import FuzzStats, check_input, check_study_input, make_inputs, make_study_inputs


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--inputs", type=int, default=12_000)
    parser.add_argument("--studies", type=int, default=3_000, help="study files, loaded as `cf study` does")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--save", type=Path, default=Path(tempfile.gettempdir()) / "xhgp-fuzz-escapes")
    args = parser.parse_args()
    warnings.simplefilter("ignore", ResourceWarning)  # the devkit's split loader leaves a file open per call
    provider = dsl.compiler.SceneProvider()
    escaped = []
    for kind, inputs, check in (
        (
            "scenario files",
            make_inputs(args.inputs, args.seed),
            lambda t, d, st: check_input(t, d, provider, st),
        ),
        ("study files", make_study_inputs(args.studies, args.seed), check_study_input),
    ):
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
    if escaped:
        args.save.mkdir(parents=True, exist_ok=True)
        for i, (kind, text, what) in enumerate(escaped):
            path = args.save / f"escape-{i:03d}.yaml"
            path.write_text(text, encoding="utf-8", errors="surrogatepass")
            print(f"escaped, {kind} ({what}) -> {path}")


if __name__ == "__main__":
    main()
