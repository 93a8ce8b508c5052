"""Fuzzing a user's predictor: a plain predictor whose output, construction or metadata is damaged in one or
two random ways, loaded and run the way `cf run --predictor module:Class` does.

Each case ends one of three ways: it predicted (and what it returned passes the output checks), it was one
`PredictorError` naming the predictor, or it escaped (any other exception, or a changed input: a predictor
must never change what another one sees). `benchmarks/fuzz_bench.py --predictors N` runs the long version.
"""

from __future__ import annotations

import importlib
import random
import sys
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

# Damage done to a correct prediction list `out` (of Prediction) inside predict(); each is one Python line.
OUTPUT_DAMAGE = [
    "object.__setattr__(out[0], 'modes', out[0].modes.astype(object))",
    "object.__setattr__(out[0], 'modes', out[0].modes.astype(str))",
    "object.__setattr__(out[0], 'modes', out[0].modes + 1j)",
    "object.__setattr__(out[0], 'modes', out[0].modes[..., :1])",
    "object.__setattr__(out[0], 'modes', out[0].modes * np.nan)",
    "object.__setattr__(out[0], 'modes', out[0].modes * np.inf)",
    "object.__setattr__(out[0], 'modes', np.repeat(out[0].modes, 30, axis=0))",
    "object.__setattr__(out[0], 'modes', out[0].modes[:0])",
    "object.__setattr__(out[0], 'probabilities', -out[0].probabilities)",
    "object.__setattr__(out[0], 'probabilities', out[0].probabilities * 3)",
    "object.__setattr__(out[0], 'probabilities', out[0].probabilities.astype(object))",
    "object.__setattr__(out[0], 'probabilities', out[0].probabilities[:0])",
    "object.__setattr__(out[0], 'probabilities', np.full(len(out[0].probabilities), np.nan))",
    "object.__setattr__(out[0], 'token', 'not-the-token')",
    "object.__setattr__(out[0], 'token', 12)",
    "out = out + out",
    "out = []",
    "out = None",
    "out = 'modes'",
    "out = [None]",
    "out = iter(out)",
    "out = {0: out[0]}",
]
# Damage to the predictor itself: what predict() does before it returns, and what the class declares.
BEHAVIOUR_DAMAGE = [
    "inputs[0].scene.focal.future[:] += 100.0",
    "inputs[0].scene.agents[0].history[:] = 0.0",
    "print('a predictor talking on stdout')",
    "sys.exit(3)",
    "raise SystemExit('done')",
    "raise RuntimeError('a bug')",
    "raise MemoryError()",
    "raise RecursionError()",
    "import os; os.environ['XHGP_FUZZ_TOUCHED'] = '1'",
]
CLASS_DAMAGE = [
    "capabilities = property(lambda self: 1 / 0)",
    "capabilities = 'attention'",
    "capabilities = None",
    "identity = property(lambda self: 1 / 0)",
    "identity = None",
    "identity = 'x' * 10000",
    "name = 'x\\n'",
    "name = ''",
    "name = 'a' * 300",
    "name = 'XHGP-TOWN'",
    "name = None",
    "def __init__(self): raise SystemExit(7)",
    "def __init__(self): raise ValueError('cannot make it')",
    "predict = None",
]

TEMPLATE = textwrap.dedent("""
    import sys
    import numpy as np
    from xhgp.inference import Prediction

    def straight(scene, seed, k=2):
        m = np.zeros((k, 12, 2))
        m[..., 1] = np.arange(1, 13)
        return Prediction.of_modes(scene.token, seed, m, scene.to_global(m), np.full(k, 1.0 / k))

    class Fuzzed:
        capabilities = frozenset()
        identity = "fuzzed"
        name = "fuzzed"
    {class_lines}
        def predict(self, inputs, seed):
    {behaviour_lines}
            out = [straight(i.scene, seed) for i in inputs]
    {output_lines}
            return out
""")


@dataclass
class PredictorFuzzStats:
    cases: int = 0
    predicted: int = 0
    refused: int = 0
    escaped: list[tuple[str, str]] = field(default_factory=list)  # (the damage, what escaped)

    def summary(self) -> str:
        return (
            f"{self.cases} predictors: {self.predicted} predicted, {self.refused} refused with one "
            f"PredictorError, {len(self.escaped)} escaped"
        )


def make_predictor_cases(count: int, seed: int) -> list[dict[str, list[str]]]:
    """`count` damaged predictors: one to two kinds of damage each, the same for the same seed."""
    rng = random.Random(seed)
    cases = []
    for _ in range(count):
        case: dict[str, list[str]] = {"class": [], "behaviour": [], "output": []}
        for _ in range(rng.randint(1, 2)):
            kind = rng.choice(["output", "output", "behaviour", "class"])
            pool = {"output": OUTPUT_DAMAGE, "behaviour": BEHAVIOUR_DAMAGE, "class": CLASS_DAMAGE}[kind]
            case[kind].append(rng.choice(pool))
        cases.append(case)
    return cases


def predictor_source(case: dict[str, list[str]]) -> str:
    def indent(lines: list[str], depth: int) -> str:
        return "\n".join(" " * depth + line for line in lines)

    return TEMPLATE.format(
        class_lines=indent(case["class"], 4),
        behaviour_lines=indent(case["behaviour"], 8),
        output_lines=indent(case["output"], 8),
    )


def check_predictor_case(case: dict, directory: Path, inputs: list, stats: PredictorFuzzStats) -> None:
    """Load and run one damaged predictor as `cf run --predictor` does; record how it ended."""
    from xhgp.inference.predictor_spec import PredictorError, load_predictor

    stats.cases += 1
    module = f"fuzzed_predictor_{stats.cases}"
    (directory / f"{module}.py").write_text(predictor_source(case))
    sys.path.insert(0, str(directory))
    before = [(i.scene.focal.future.copy(), [a.history.copy() for a in i.scene.agents]) for i in inputs]
    what = "; ".join(line for lines in case.values() for line in lines)
    try:
        predictor = load_predictor(f"{module}:Fuzzed")
        out = predictor.predict(inputs, seed=0)
        if len(out) != len(inputs):
            raise AssertionError(f"{len(out)} predictions for {len(inputs)} inputs were let through")
        stats.predicted += 1
    except PredictorError as exc:
        if "\n" in str(exc).strip() and "Traceback" in str(exc):
            stats.escaped.append((what, "a PredictorError carrying a traceback"))
        else:
            stats.refused += 1
    except Exception as exc:  # the escapes this fuzzer exists to find
        stats.escaped.append((what, f"{type(exc).__name__}: {str(exc)[:200]}"))
    except SystemExit as exc:
        stats.escaped.append((what, f"SystemExit({exc.code}) reached the caller"))
    finally:
        sys.path.remove(str(directory))
        sys.modules.pop(module, None)
        importlib.invalidate_caches()
    for i, (future, histories) in zip(inputs, before, strict=True):
        if not np.array_equal(i.scene.focal.future, future) or not all(
            np.array_equal(a.history, h) for a, h in zip(i.scene.agents, histories, strict=True)
        ):
            stats.escaped.append((what, "an input another predictor sees was changed"))
