"""What a study needs from outside its file, checked before any work and located at its key: the
checkpoint, the dataroot and version, a split with samples, and the listed tokens in it. `xhgp cf check`,
`cf study`, `cf faithfulness` and `cf training-data` all ask it, so a file `cf check` calls ok does not stop
one of them later.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from dsl.study_file import StudySpec
from xhgp.data.dataset import MissingDataroot
from xhgp.errors import UserError
from xhgp.model.checkpoint_files import path_exists, resolve_checkpoint
from xhgp.problems import Problem, ScenarioError
from xhgp.yaml_source import load_source

if TYPE_CHECKING:
    from xhgp.data.provider import SceneProvider


def study_problems(spec: StudySpec, provider: SceneProvider) -> list[Problem]:
    """Every problem of `spec` that needs the file system; [] when it can run."""
    source = spec.source if spec.source is not None else load_source(Path(spec.file))
    data = source.data if isinstance(source.data, dict) else {}
    problems = []
    if spec.checkpoint is not None:
        checkpoint = resolve_checkpoint(spec.checkpoint)
        if not path_exists(checkpoint):
            problems.append(
                source.problem(
                    ("checkpoint",),
                    f"no checkpoint at {checkpoint}",
                    expected="a checkpoint file (relative to this file) or a shipped checkpoint's name",
                )
            )
        elif not checkpoint.is_file():
            problems.append(source.problem(("checkpoint",), f"{checkpoint} is not a regular file"))
    samples = data.get("samples", {})
    where = ("samples", "dataroot") if "dataroot" in samples else ("samples",)
    try:
        dataset = provider.dataset(spec.dataroot, spec.version)
        split = list(dataset.splits.get(spec.samples.split, []))
    except (UserError, OSError) as exc:
        key = ("samples", "version") if "version" in samples and "dataroot" not in samples else where
        if isinstance(exc, MissingDataroot) and exc.command:
            message, hint = (
                f"cannot open the dataset: {exc.root} does not exist",
                f"make it with `{exc.command}`",
            )
            problems.append(source.problem(key, message, hint=hint))
        else:
            problems.append(source.problem(key, f"cannot open the dataset: {exc}"))
        return problems
    if not split:
        problems.append(
            source.problem(("samples", "split"), f"split {spec.samples.split} of this dataset has no samples")
        )
        return problems
    known = set(split)
    for i, token in enumerate(spec.samples.tokens):
        if token not in known:
            problems.append(
                source.problem(
                    ("samples", "tokens", i), f"token {token!r} is not in split {spec.samples.split}"
                )
            )
    return problems


def check_study(spec: StudySpec, provider: SceneProvider) -> None:
    """Raise one ScenarioError with every problem of `study_problems`, sorted by position."""
    problems = study_problems(spec, provider)
    if problems:
        raise ScenarioError(sorted(problems, key=lambda p: (p.line, p.column)))
