"""Bad input never escapes: fuzzed scenario files either compile or are reported with a location.

A quick seeded run here (XHGP_FUZZ_EXAMPLES inputs, default 600) and the saved corpus of every input that
ever escaped; the long run (12,000 inputs and more) is benchmarks/fuzz_bench.py.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from dsl.compiler import compile_file
from tests.dsl.fuzzing import CORPUS, FuzzStats, check_input, corpus_inputs, make_inputs
from xhgp.problems import MAX_SHOWN, ScenarioError

EXAMPLES = int(os.environ.get("XHGP_FUZZ_EXAMPLES", "600"))


def _report(stats: FuzzStats) -> str:
    lines = [stats.summary()]
    lines += [f"ESCAPED ({what}):\n{text[:400]}" for text, what in stats.escaped[:10]]
    return "\n".join(lines)


VALID = {
    "negative-zero-std",
    "normal-sweep-negative-zero-std",
    "token-focal-selector",
    "yaml-1-1-numbers",
}  # these compile now; the rest are errors


@pytest.mark.parametrize("path", sorted(CORPUS.glob("*.yaml")), ids=lambda p: p.stem)
def test_the_saved_corpus_of_escapes_never_escapes_again(path, provider, tmp_path):
    stats = FuzzStats()
    check_input(corpus_inputs([path])[0], tmp_path, provider, stats)
    assert stats.escaped == [], _report(stats)
    assert stats.compiled == (path.stem.split("-", 1)[1] in VALID)


def test_the_corpus_is_there():
    assert len(list(CORPUS.glob("*.yaml"))) >= 29, f"the corpus in {CORPUS} is missing files"


def test_seeded_fuzzing_finds_no_escape(provider, tmp_path):
    stats = FuzzStats()
    for text in make_inputs(EXAMPLES, seed=0):
        check_input(text, tmp_path, provider, stats)
    print(_report(stats))
    assert stats.inputs == EXAMPLES and stats.compiled > 0 and stats.reported > 0
    assert stats.escaped == [], _report(stats)


def test_twenty_thousand_errors_are_counted_not_all_printed(provider, tmp_path):
    path = tmp_path / "many.yaml"
    path.write_text("version: 1\nedits:\n" + "- {op: no_such_op}\n" * 20_000)
    with pytest.raises(ScenarioError) as exc:
        compile_file(path, provider)
    text = str(exc.value)
    assert len(exc.value.problems) >= 20_000  # each bad op, and the list being longer than 200 edits
    assert (
        len(text.splitlines()) == MAX_SHOWN + 2
        and f"and {len(exc.value.problems) - MAX_SHOWN} more problems" in text
    )
    assert len(text) < 30_000


def test_long_values_are_cut_in_messages(provider, tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text("version: 1\nname: " + "x" * 50_000 + "!\n")
    with pytest.raises(ScenarioError) as exc:
        compile_file(path, provider)
    assert len(str(exc.value)) < 1_000


def test_yaml_1_2_numbers_and_words(tmp_path):
    from xhgp.yaml_source import parse_yaml

    data = parse_yaml("a: 1e-1\nb: 1e3\nc: off\nd: 010\ne: 1:30\nf: yes\ng: True\n").data
    assert data == {"a": 0.1, "b": 1000.0, "c": "off", "d": 10, "e": "1:30", "f": "yes", "g": True}
    assert Path(__file__).name  # (a pure parse: no dataset needed)


def test_fuzzed_study_files_load_or_are_reported(tmp_path):
    from tests.dsl.fuzzing import check_study_input, make_study_inputs

    stats = FuzzStats()
    for text in make_study_inputs(300, seed=0):
        check_study_input(text, tmp_path, stats)
    print(_report(stats))
    assert stats.compiled > 0 and stats.reported > 0
    assert stats.escaped == [], _report(stats)


STUDY_CORPUS = CORPUS / "studies"


@pytest.mark.parametrize("path", sorted(STUDY_CORPUS.glob("*.yaml")), ids=lambda p: p.stem)
def test_the_saved_corpus_of_study_files_is_reported_with_a_location(path, tmp_path):
    from tests.dsl.fuzzing import check_study_input

    stats = FuzzStats()
    check_study_input(path.read_text(), tmp_path, stats)
    assert stats.escaped == [] and stats.reported == 1, _report(stats)


def test_a_study_names_the_line_of_a_scenario_file_it_cannot_open():
    from dsl.study_file import load_study

    for name, what in [
        ("001-scenario-file-missing", "no such file"),
        ("000-scenario-file-is-a-device", "not a regular file"),
    ]:
        with pytest.raises(ScenarioError) as exc:
            load_study(STUDY_CORPUS / f"{name}.yaml")
        (problem,) = exc.value.problems
        assert problem.file.endswith(f"{name}.yaml") and (problem.line, problem.column) == (5, 13)
        assert what in problem.message and problem.path == ("scenarios", 0, "file")


def test_cf_check_of_a_device_exits_2_with_one_line(demo_cache):
    from tests.test_cli import _run

    proc = _run(["cf", "check", "/dev/zero"], demo_cache)
    assert (
        proc.returncode == 2
        and "/dev/zero: error: (document): not a regular file (a character device)" in proc.stderr
    )


def test_fuzzed_training_configs_load_or_are_reported(tmp_path):
    from tests.dsl.fuzzing import check_config_input, make_config_inputs

    stats = FuzzStats()
    for text in make_config_inputs(300, seed=0):
        check_config_input(text, tmp_path, stats)
    assert stats.inputs == 300 and stats.compiled > 0 and stats.reported > 0
    assert stats.escaped == [] and stats.without_line == 0, _report(stats)


def test_fuzzed_names_never_become_a_bad_folder_or_miss_a_registry(provider, tmp_path):
    from tests.dsl.fuzzing import check_name_input, make_name_inputs

    stats = FuzzStats()
    for text in make_name_inputs(150, seed=0):
        check_name_input(text, tmp_path, provider, stats)
    assert stats.inputs == 150 and stats.compiled > 0 and stats.reported > 100
    assert stats.escaped == [], _report(stats)
