"""A seeded, mutation- and grammar-based fuzzer of scenario files, shared by the test suite
(tests/dsl/test_fuzz.py, a quick run) and benchmarks/fuzz_bench.py (the long run).

Every input goes through the path of `xhgp cf check` (`compile_file`). It either compiles, or is reported as
a `ScenarioError` (located problems); anything else - another exception, or more than `TIME_LIMIT_S` - is an
escape. Inputs are made from the shipped scenario files: document mutations (type swaps, deleted, renamed and
added keys, huge numbers, NaN / inf, bad units, long and unicode strings, selectors, sweeps, expectations) and
text mutations (control characters and NUL bytes, tabs, truncation, duplicated keys, deep nesting, anchors and
aliases, binary junk, `extends` to itself, to a missing file or through odd paths).
"""

from __future__ import annotations

import copy
import random
import resource
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

# The compiler imports the graph code (and PyG) on the first graph edit. That one-time import is not what a
# case's time limit is for: on a loaded machine it alone can exceed TIME_LIMIT_S, and an import cut short
# leaves PyG half-initialised for every later case.
import xhgp.graph  # noqa: F401
from dsl.compiler import SceneProvider, compile_file
from dsl.compose import load_document
from dsl.study_file import is_study_file
from xhgp.problems import ScenarioError

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted(
    p for p in (ROOT / "scenarios").rglob("*.yaml") if not is_study_file(p)
)  # scenario files only
CORPUS = Path(__file__).resolve().parent / "fuzz_corpus"
TIME_LIMIT_S = 10.0

JUNK = [
    None,
    True,
    False,
    0,
    -1,
    7,
    10**6,
    -(10**6),
    10**40,
    3.5,
    -0.0,
    1e-300,
    1e308,
    float("nan"),
    float("inf"),
    float("-inf"),
    "",
    " ",
    "x" * 5000,
    "10 m",
    "3 s",
    "80 %",
    "-5 km/h",
    "1e400 s",
    "1e308 km",
    "1e400 deg",
    "12 kg",
    "m",
    "1e-1",
    "focal",
    "vehicle.*",
    "human.*",
    "${x}",
    "${seed}",
    "agent:focal",
    "agent:nobody",
    "global",
    "é漢字\u202e",
    "\t",
    "0x1f",
    "[1, 2]",
    [],
    [1, 2, 3],
    [[[]]],
    {},
    {"a": 1},
    {"op": "drop_edges"},
    {"token": "focal"},
    {"role": "focal"},
    {"static": False},
    {"nearest": 0},
    {"range": {"start": 0, "stop": 1, "step": 0}},
    {"uniform": {"low": 1, "high": 0}, "samples": 3},
    {"normal": {"mean": 0, "std": -1}, "samples": 2},
]
KEYS = [
    "nearest",
    "count",
    "frame",
    "along",
    "zzz",
    "op",
    "agents",
    "at",
    "quantity",
    "of",
    "below",
    "between",
    "beyond_noise",
    "known_failure",
    "method",
    "not",
    "static",
    "lanes",
    "ids",
    "model_seed",
    "extends",
    "any",
]
OPS = [
    "insert_agent",
    "remove_agents",
    "modify_trajectory",
    "drop_lanes",
    "lane_recall",
    "agent_recall",
    "history_noise",
    "drop_edges",
    "no_such_op",
]


@dataclass
class FuzzStats:
    inputs: int = 0
    compiled: int = 0
    reported: int = 0
    without_line: int = 0  # reported, but some problem has no line:column
    escaped: list[tuple[str, str]] = field(default_factory=list)  # (input text, what escaped)
    slowest_s: float = 0.0
    slowest_input: str = ""

    def summary(self) -> str:
        return (
            f"{self.inputs} inputs: {self.compiled} compiled, {self.reported} reported with a location "
            f"({self.without_line} of them with a problem without line:column), "
            f"{len(self.escaped)} escaped; slowest {self.slowest_s:.2f} s; "
            f"max RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB"
        )


def base_documents() -> list[dict]:
    return [load_document(p).data for p in SCENARIOS if p.name != "base.yaml"]


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _paths(v, (*prefix, i))


def mutate_document(doc: dict, rng: random.Random) -> dict:
    doc = copy.deepcopy(doc)
    for _ in range(rng.randint(1, 4)):
        paths = [p for p in _paths(doc) if p]
        if not paths:
            break
        path = rng.choice(paths)
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        action = rng.choice(["replace", "replace", "delete", "add_key", "rename", "op", "grow"])
        last = path[-1]
        if action == "replace":
            parent[last] = copy.deepcopy(rng.choice(JUNK))
        elif action == "delete" and isinstance(parent, dict):
            parent.pop(last, None)
        elif action == "add_key" and isinstance(parent, dict):
            parent[rng.choice(KEYS)] = copy.deepcopy(rng.choice(JUNK))
        elif action == "rename" and isinstance(parent, dict) and isinstance(last, str):
            parent[last + rng.choice(["s", "_", "", "X"])] = parent.pop(last)
        elif action == "op" and isinstance(parent, dict) and "op" in parent:
            parent["op"] = rng.choice(OPS)
        elif action == "grow" and isinstance(parent, list):
            parent.extend(copy.deepcopy(parent[:1]) * rng.randint(1, 50))
    return doc


def _dump(doc) -> str:
    try:
        return yaml.safe_dump(doc, allow_unicode=True, sort_keys=False)
    except yaml.YAMLError:
        return repr(doc)


def mutate_text(text: str, rng: random.Random) -> str:
    kind = rng.choice(
        [
            "control",
            "nul",
            "tab",
            "truncate",
            "duplicate",
            "nest",
            "alias",
            "bomb",
            "binary",
            "flip",
            "extends_self",
            "extends_missing",
            "extends_nul",
            "tag",
            "bigint",
            "unicode",
        ]
    )
    lines = text.splitlines(keepends=True) or [""]
    i = rng.randrange(len(lines))
    if kind == "control":
        return text[: len(text) // 2] + chr(rng.choice([1, 7, 8, 11, 12, 27, 127])) + text[len(text) // 2 :]
    if kind == "nul":
        return text.replace(":", ":\x00", 1)
    if kind == "tab":
        lines[i] = "\t" + lines[i]
        return "".join(lines)
    if kind == "truncate":
        return text[: rng.randrange(max(1, len(text)))]
    if kind == "duplicate":
        return "".join([*lines[: i + 1], lines[i], *lines[i + 1 :]])
    if kind == "nest":
        depth = rng.choice([40, 200, 600])
        return text + "params: {deep: " + "[" * depth + "1" + "]" * depth + "}\n"
    if kind == "alias":
        return text + "params: &p {a: *p}\n" if rng.random() < 0.5 else text + "x: &a [*a]\n"
    if kind == "bomb":
        levels = ["a: &a [1,1,1,1,1,1,1,1,1]"] + [
            f"{chr(98 + k)}: &{chr(98 + k)} [" + ",".join([f"*{chr(97 + k)}"] * 9) + "]" for k in range(8)
        ]
        return (
            "version: 1\nexpect:\n  - name: n\n    quantity: mass_moved\n    at_most: 1\nparams:\n"
            + "".join(f"  {line}\n" for line in levels)
        )
    if kind == "binary":
        return "".join(chr(rng.randrange(0, 256)) for _ in range(rng.randint(1, 300)))
    if kind == "flip":
        pos = rng.randrange(max(1, len(text)))
        return text[:pos] + chr(rng.randrange(32, 127)) + text[pos + 1 :]
    if kind == "extends_self":
        return "extends: f.yaml\n" + text
    if kind == "extends_missing":
        return "extends: nowhere/missing.yaml\n" + text
    if kind == "extends_nul":
        return (
            rng.choice(['extends: "a\\0b.yaml"\n', "extends: " + "a" * 300 + ".yaml\n", "extends: /\n"])
            + text
        )
    if kind == "tag":
        return text + rng.choice(
            [
                "model_seed: !!int abc\n",
                "x: !!bool maybe\n",
                "x: !!float ''\n",
                "x: !!python/object:os.system [ls]\n",
                "x: !!binary aGk=\n",
            ]
        )
    if kind == "bigint":
        return text.replace("seed: ", "seed: " + "9" * rng.choice([20, 400, 5000]), 1)
    return text.replace("name: ", "name: \u202e\ufeff漢字", 1)


TIMES = ["1e-7 s", "0.25 s", "0 s", "-1 s", "6.5 s", "1e308 s", "3 m", "3", 3, 0.5, "nan s", "3 s", "6 s"]
LENGTHS = ["5 s", "10 m", "1e400 m", "-3 m", "inf m", "10 km/h", 10, "x", None, [], "1e308 km"]
PATHS = [
    "/dev/zero",
    "/dev/null",
    "/proc/self/mem",
    "/tmp",
    "nul\x00byte",
    "",
    "../" * 40,
    "missing.yaml",
    "x" * 5000,
    "/",
    "é漢字.yaml",
]


def mutate_expectation(doc: dict, rng: random.Random) -> dict:
    """A unit or time of one expectation replaced: `at`, `lanes.near` and thresholds."""
    doc = copy.deepcopy(doc)
    items = doc.get("expect") if isinstance(doc.get("expect"), list) else None
    if not items:
        doc["expect"] = items = [
            {
                "quantity": "route_probability",
                "lanes": {"near": {"x": 0, "y": 10, "distance": 5}},
                "of": "change",
                "below": 0.5,
            }
        ]
    item = rng.choice(items)
    if not isinstance(item, dict):
        return doc
    kind = rng.choice(["at", "near", "threshold"])
    if kind == "at":
        item["at"] = rng.choice(TIMES)
    elif kind == "near":
        item["lanes"] = {
            "near": {"x": rng.choice(LENGTHS), "y": rng.choice(LENGTHS), "distance": rng.choice(LENGTHS)}
        }
    else:
        key = rng.choice(["below", "above", "at_most", "at_least", "between"])
        for k in ("below", "above", "at_most", "at_least", "between"):
            item.pop(k, None)
        item[key] = (
            [rng.choice(LENGTHS), rng.choice(LENGTHS)] if key == "between" else rng.choice(LENGTHS + TIMES)
        )
    return doc


def _mutated(bases: list[dict], count: int, seed: int, specific, cuts: tuple[float, float]) -> list[str]:
    """`count` inputs from `bases`: a generic document mutation below cuts[0], the `specific` one below
    cuts[1], a text mutation above; the same for the same seed."""
    rng = random.Random(seed)
    out = []
    for _ in range(count):
        doc = rng.choice(bases)
        draw = rng.random()
        if draw < cuts[0]:
            out.append(_dump(mutate_document(doc, rng)))
        elif draw < cuts[1]:
            out.append(_dump(specific(doc, rng)))
        else:
            out.append(mutate_text(_dump(doc), rng))
    return out


def make_inputs(count: int, seed: int) -> list[str]:
    """`count` fuzz inputs (YAML text), the same for the same seed."""
    return _mutated(base_documents(), count, seed, mutate_expectation, (0.55, 0.7))


class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout()


def _record(text: str, stats: FuzzStats, load) -> None:
    """Run `load()` on one input within TIME_LIMIT_S and record how it ended: it loaded, it was reported
    as a located ScenarioError, or it escaped (anything else, or too slow)."""
    stats.inputs += 1
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, TIME_LIMIT_S)
    t0 = time.perf_counter()
    try:
        load()
        stats.compiled += 1
    except ScenarioError as exc:
        if not exc.problems or not all(p.file for p in exc.problems):
            stats.escaped.append((text, "a ScenarioError without located problems"))
        else:
            stats.reported += 1
            stats.without_line += any(p.line == 0 for p in exc.problems)
    except _Timeout:
        stats.escaped.append((text, f"more than {TIME_LIMIT_S:g} s"))
    except Exception as exc:  # the escapes this fuzzer exists to find
        stats.escaped.append((text, f"{type(exc).__name__}: {str(exc)[:200]}"))
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    elapsed = time.perf_counter() - t0
    if elapsed > stats.slowest_s:
        stats.slowest_s, stats.slowest_input = elapsed, text[:200]


def check_input(text: str, directory: Path, provider: SceneProvider, stats: FuzzStats) -> None:
    """Compile one input the way `xhgp cf check` does and record how it ended."""
    path = directory / "f.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _record(text, stats, lambda: compile_file(path, provider))


def corpus_inputs(paths: list[Path] | None = None) -> list[str]:
    """Every input that ever escaped (or the given corpus files), kept as regression cases."""
    paths = sorted(CORPUS.glob("*.yaml")) if paths is None else paths
    return [p.read_text(encoding="utf-8", errors="surrogatepass") for p in paths]


def study_documents() -> list[dict]:
    return [yaml.safe_load(p.read_text()) for p in sorted((ROOT / "scenarios" / "studies").glob("*.yaml"))]


def mutate_study(doc: dict, rng: random.Random) -> dict:
    """Study-specific mutations: a scenario's `file:` (devices, folders, NUL bytes, missing files), its
    inline scenario's expectations, and `samples:` / `checkpoint:`."""
    doc = copy.deepcopy(doc)
    kind = rng.choice(["file", "file", "inline", "samples", "checkpoint"])
    scenarios = doc.get("scenarios") if isinstance(doc.get("scenarios"), list) else []
    if kind == "file" and scenarios and isinstance(scenarios[0], dict):
        item = rng.choice([s for s in scenarios if isinstance(s, dict)])
        item.pop("scenario", None)
        item["file"] = rng.choice([*PATHS, *JUNK[:8]])
    elif kind == "inline" and scenarios and isinstance(scenarios[0], dict):
        item = rng.choice([s for s in scenarios if isinstance(s, dict)])
        item.pop("file", None)
        item["scenario"] = {
            k: v
            for k, v in mutate_expectation({"edits": [{"op": "lane_recall", "recall": 0.5}]}, rng).items()
        }
    elif kind == "samples" and isinstance(doc.get("samples"), dict):
        key = rng.choice(
            ["dataroot", "split", "tokens", "min_speed", "max_speed", "every", "limit", "category"]
        )
        doc["samples"][key] = rng.choice([*PATHS, *JUNK, *LENGTHS])
    else:
        doc["checkpoint"] = rng.choice([*PATHS, *JUNK[:8]])
    return doc


def make_study_inputs(count: int, seed: int) -> list[str]:
    """Mutated study files (the scenario files' mutations, and study-specific ones)."""
    return _mutated(study_documents(), count, seed, mutate_study, (0.45, 0.8))


def check_study_input(text: str, directory: Path, stats: FuzzStats) -> None:
    """Load one study file the way `xhgp cf check` and `xhgp cf study` do before they run anything: the
    file, then what it needs from outside (checkpoint, dataroot, tokens)."""
    from dsl.study_file import load_study
    from runner.studies.preflight import check_study

    path = directory / "study.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _record(text, stats, lambda: check_study(load_study(path), _study_provider()))


_PROVIDERS: list = []


def _study_provider():
    """One SceneProvider for every study input (datasets opened once, as a long `cf check` would)."""
    if not _PROVIDERS:
        from xhgp.data.provider import SceneProvider

        _PROVIDERS.append(SceneProvider())
    return _PROVIDERS[0]


# Names that become paths or are matched against registries: too long for a file system, a trailing
# newline, a registry name in another case, control bytes.
NAMES = [
    "a" * 129,
    "a" * 300,
    "x\n",
    "xhgp-town\n",
    "XHGP-TOWN",
    " xhgp-town",
    "physics:cv",
    "v1.0-mini\n",
    "v1.0-" + "m" * 300,
    "../" * 100 + "x",
    "a/b",
    "\x00",
    "ok-name",
]
NAME_KEYS = [
    ("name",),
    ("scene", "version"),
    ("scene", "dataroot"),
    ("extends",),
    ("expect", 0, "known_failure_for"),
    ("samples", "version"),
    ("samples", "dataroot"),
    ("checkpoint",),
]


def mutate_names(doc: dict, rng: random.Random) -> dict:
    """One name-like value (a name, version, dataroot, extends, checkpoint, known_failure_for) replaced by
    one of NAMES."""
    doc = copy.deepcopy(doc)
    key = rng.choice(NAME_KEYS)
    value = rng.choice(NAMES)
    if key[0] == "expect":
        items = doc.get("expect") if isinstance(doc.get("expect"), list) else []
        if items and isinstance(items[0], dict):
            items[0]["known_failure"] = items[0].get("known_failure") or "fuzzed"
            items[0]["known_failure_for"] = [value]
        return doc
    parent = doc
    for k in key[:-1]:
        if not isinstance(parent.get(k), dict):
            parent[k] = {}
        parent = parent[k]
    parent[key[-1]] = value
    return doc


def make_name_inputs(count: int, seed: int) -> list[str]:
    """Scenario files whose names, versions and paths are too long, end in a newline or miss a registry."""
    return _mutated(base_documents(), count, seed, mutate_names, (0.1, 0.9))


def check_name_input(text: str, directory: Path, provider: SceneProvider, stats: FuzzStats) -> None:
    """Compile one input as `cf check` does; a file that compiles with a name that cannot be a folder (over
    128 characters, a newline) or a built-in predictor spelled otherwise is silently wrong: an escape."""
    from xhgp.names import builtin_predictor_names

    path = directory / "f.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    compiled: list = []
    _record(text, stats, lambda: compiled.extend(compile_file(path, provider)))
    builtin = {b.casefold(): b for b in builtin_predictor_names()}
    for c in compiled[:1]:
        name = c.scenario.name or ""
        wrong = len(name) > 128 or "\n" in name
        for e in c.expectations:
            wrong |= any(builtin.get(k.strip().casefold(), k) != k for k in e.known_failure_for)
        if wrong:
            stats.compiled -= 1
            stats.escaped.append((text, f"compiled although silently wrong: name {name[:40]!r}"))


def config_documents() -> list[dict]:
    configs = sorted((ROOT / "configs").glob("*.yaml")) + sorted(
        (ROOT / "configs" / "ablation").glob("*.yaml")
    )
    return [yaml.safe_load(p.read_text()) for p in configs]


CONFIG_NUMBERS = [0, -1, -5, 0.0, -0.0, 1e-320, 1e308, float("nan"), float("inf"), 2**63, "1e-3", "8", True]


def mutate_config(doc: dict, rng: random.Random) -> dict:
    """A training config's number out of range (epochs 0, lr NaN, batch size -1, ...), a path replaced by
    a device, folder or overlong name, or a model key renamed."""
    doc = copy.deepcopy(doc)
    kind = rng.choice(["number", "number", "path", "model"])
    numbers = [k for k, v in doc.items() if isinstance(v, (int, float)) and not isinstance(v, bool)]
    if kind == "number" and numbers:
        doc[rng.choice(numbers)] = rng.choice(CONFIG_NUMBERS)
    elif kind == "path":
        key = rng.choice(["dataroot", "init_checkpoint", "counterfactual_data", "version", "train_split"])
        doc[key] = rng.choice([*PATHS, *NAMES])
    elif isinstance(doc.get("model"), dict) and doc["model"]:
        model = doc["model"]
        key = rng.choice(sorted(model))
        if rng.random() < 0.5:
            model[key + "_"] = model.pop(key)
        else:
            model[key] = rng.choice([*CONFIG_NUMBERS, *JUNK[:20]])
    return doc


def make_config_inputs(count: int, seed: int) -> list[str]:
    """Mutated training configs (the generic mutations, config-specific ones and text mutations)."""
    return _mutated(config_documents(), count, seed, mutate_config, (0.35, 0.75))


def check_config_input(text: str, directory: Path, stats: FuzzStats) -> None:
    """Load one training config the way `xhgp train --config` does before it trains anything."""
    from xhgp.training.config import load_train_config

    path = directory / "config.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _record(text, stats, lambda: load_train_config(path))
