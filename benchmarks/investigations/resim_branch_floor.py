"""What one re-simulated query costs the CPU at least, with the fork-per-query design of xhgp/resim/worker.py:

    python benchmarks/investigations/resim_branch_floor.py [--every 8] [--queries 256]

The queries are those `xhgp cf training-data scenarios/training/counterfactuals-dense.yaml
--variants-per-sample 2` sends its re-simulator for every `--every`-th selected train sample (compiled in a
spawned process, as a worker does; this process never imports torch, so it may fork). The replay then
answers the first `--queries` of them several ways, each branch a forked child reaped with `os.wait4`, whose
resource usage is the child's own CPU time and page faults:

- fork and exit: the child does nothing (the price of the copy-on-write address space alone);
- 12 steps: the child simulates the horizon and nothing else (SUMO's own work, and the pages it writes);
- the branch: what a query does (`worker._branch`: edits, recording, conversion, the pickled answer).

Besides, the replay process's own CPU per query (advancing to each query's step, forking, reading answers),
from `resource.getrusage`. The sum is the CPU a query needs whatever the executor; on N cores no schedule
answers faster than N / that sum queries a second.
"""

from __future__ import annotations

import argparse
import gc
import multiprocessing as mp
import os
import pickle
import resource
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "scenarios/training/counterfactuals-dense.yaml"
sys.path.insert(0, str(ROOT))


def capture(study: str, out: str, every: int) -> None:
    """In a spawned process: every query the training-data worker would send for the thinned study."""
    from runner.studies.study import select_samples
    from runner.studies.training_data import CounterfactualWorker, DataArgs
    from runner.studies.training_inputs import training_spec
    from xhgp.data.provider import SceneProvider
    from xhgp.resim.resimulate import Resimulator, sample_step

    spec = yaml.safe_load(Path(study).read_text())
    spec["samples"]["every"] = int(spec["samples"].get("every", 1)) * every
    spec["samples"]["dataroot"] = str((Path(study).parent / spec["samples"]["dataroot"]).resolve())
    thinned = Path(out).with_suffix(".yaml")
    thinned.write_text(yaml.safe_dump(spec, sort_keys=False))
    provider = SceneProvider()
    tokens = select_samples(training_spec([str(thinned)], provider), provider)
    worker = CounterfactualWorker(DataArgs((str(thinned),), 2, threads=1))
    tokens.sort(key=lambda t: sample_step(worker.dataset.nusc, t.split("_")[1]))
    queries = []

    def keep(self, batch):  # record instead of simulating; the answers are refusals nobody reads
        queries.extend(batch)
        from xhgp.resim.worker import SimulatedFuture

        return [SimulatedFuture(q.key, q.step, refused="captured") for q in batch]

    Resimulator._batch = keep
    for start in range(0, len(tokens), 32):
        worker.evaluate(tuple(tokens[start : start + 32]))
    Path(out).write_bytes(pickle.dumps((worker.bundle.options(), queries)))


def reaped(pid: int) -> tuple[float, float, int]:
    """(user s, system s, minor faults) of a finished child."""
    _, _, usage = os.wait4(pid, 0)
    return usage.ru_utime, usage.ru_stime, usage.ru_minflt


def branch_costs(options: list[str], queries: list, body) -> tuple[float, float, float, float, float]:
    """Per query: child user ms, child system ms, child faults, replay user ms, replay system ms."""
    from xhgp.resim import worker

    child = [0.0, 0.0, 0]
    worker.advance_to(options, queries[0].step)
    before = resource.getrusage(resource.RUSAGE_SELF)
    for query in queries:
        worker._REPLAY.advance(query.step)
        read_end, write_end = os.pipe()
        pid = os.fork()
        if pid == 0:
            gc.disable()
            os.close(read_end)
            payload = body(worker, query)
            with os.fdopen(write_end, "wb") as out:
                out.write(payload)
            os._exit(0)
        os.close(write_end)
        with os.fdopen(read_end, "rb") as inp:
            inp.read()
        for i, value in enumerate(reaped(pid)):
            child[i] += value
    after = resource.getrusage(resource.RUSAGE_SELF)
    worker._REPLAY.close()
    n = len(queries)
    return (
        1e3 * child[0] / n,
        1e3 * child[1] / n,
        child[2] / n,
        1e3 * (after.ru_utime - before.ru_utime) / n,
        1e3 * (after.ru_stime - before.ru_stime) / n,
    )


def nothing(worker, query) -> bytes:
    return b""


def twelve_steps(worker, query) -> bytes:
    for _ in range(worker.FUTURE_STEPS):
        worker._REPLAY.sumo.simulationStep()
    return b""


def the_branch(worker, query) -> bytes:
    return pickle.dumps(worker._branch(worker._REPLAY.sumo, worker._REPLAY.recorder, query))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--every", type=int, default=8, help="every N-th sample of the dense study")
    parser.add_argument("--queries", type=int, default=256, help="queries answered each way")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        captured = str(Path(folder) / "queries.pkl")
        process = mp.get_context("spawn").Process(target=capture, args=(str(STUDY), captured, args.every))
        process.start()
        process.join()
        if process.exitcode:
            sys.exit(f"capturing the queries failed (exit {process.exitcode})")
        options, queries = pickle.loads(Path(captured).read_bytes())
    queries = sorted(queries, key=lambda q: q.step)[: args.queries]
    print(
        f"{len(queries)} queries of the dense study (every {args.every}th sample), steps {queries[0].step}-{queries[-1].step}"
    )
    print(
        "| the child does | child user ms | child system ms | child page faults | replay user ms | replay system ms | CPU ms a query |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, body in (("fork and exit", nothing), ("12 steps", twelve_steps), ("the branch", the_branch)):
        start = time.perf_counter()
        cu, cs, faults, ru, rs = branch_costs(options, queries, body)
        wall = (time.perf_counter() - start) / len(queries) * 1e3
        print(
            f"| {name} | {cu:.2f} | {cs:.2f} | {faults:.0f} | {ru:.2f} | {rs:.2f} | {cu + cs + ru + rs:.2f} (wall {wall:.1f}) |"
        )


if __name__ == "__main__":
    main()
