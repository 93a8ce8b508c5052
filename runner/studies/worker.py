"""What a study worker does with one sample: extract it, compile every variant onto it once, predict the
factual sample and its variants in one batch with each predictor asked for, score them, and return one
`ResultRow` each, per predictor.

A worker is built once per process (predictors, dataset, metric rasters) from picklable arguments, so the
local and Ray executors run exactly the same code. A sample or variant that cannot be edited or predicted becomes a
failed row with its message, never an exception out of the worker.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dsl.compiler import CompiledVariant, SceneProvider, compile_on
from dsl.study_file import load_study
from runner.diff import diff, identical, scored
from runner.factual_and_variants import predict_factual_and_variants
from runner.results import PredictionSummary, RunStatus
from runner.studies.store import ResultRow
from xhgp.errors import UserError
from xhgp.inference.predictor_spec import load_predictor
from xhgp.metrics.accuracy import AccuracyScorer
from xhgp.problems import ScenarioError

if TYPE_CHECKING:
    from xhgp.data.scene import Scene


FACTUAL = "factual"
ROUTES_KEPT = 5


@dataclass(frozen=True)
class WorkerArgs:
    """Everything a worker process needs to rebuild its state (picklable)."""

    study_file: str
    predictors: tuple[str, ...]  # --predictor SPECs (checkpoint files as absolute paths)
    threads: int = 0  # torch threads of the process (0: leave torch's default)


def _metrics(s: PredictionSummary) -> dict:
    routes = {">".join(r): round(p, 6) for r, p in list(s.traversals.routes.items())[:ROUTES_KEPT]}
    return {
        **{k: float(v) for k, v in s.accuracy.items()},
        "bc_loss": None if math.isnan(s.bc_loss) else float(s.bc_loss),
        "mean_speed_3s": float(s.mean_speed[5]),
        "mean_speed_6s": float(s.mean_speed[11]),
        "stop": float(s.manoeuvres["stop"]),
        "routes": json.dumps(routes, sort_keys=True),
    }


def _same_focal(scene: Scene, base: Scene) -> bool:
    """Whether an edited Scene keeps its factual's focal agent as scoring reads it (tokens, pose, recorded
    future): then one Prediction scores alike on both."""
    f, g = scene.focal, base.focal
    return (
        scene.token == base.token
        and np.array_equal(f.future, g.future)
        and f.translation == g.translation
        and f.rotation == g.rotation
        and f.instance_token == g.instance_token
    )


class StudyWorker:
    def __init__(self, args: WorkerArgs) -> None:
        import torch

        if args.threads:
            torch.set_num_threads(args.threads)
        self.spec = load_study(args.study_file)
        self.predictors = [load_predictor(p, self.spec.samples_per_prediction) for p in args.predictors]
        self.provider = SceneProvider()
        self.dataset = self.provider.dataset(self.spec.dataroot, self.spec.version)
        self.scorer = AccuracyScorer(self.dataset.extractor.helper)
        self.variants = self.spec.variants

    def evaluate(self, item: tuple[tuple[str, ...], tuple[int, ...]]) -> list[tuple[int, list[ResultRow]]]:
        """The rows of a block of samples for each predictor asked for (item: (tokens, predictor indices))
        as (predictor index, rows): per sample its factual row first, then one per variant (failed ones
        included). The block's factual samples and variants go to each predictor in one call."""
        tokens, wanted = item
        return list(zip(wanted, self._rows(tuple(tokens), tuple(wanted)), strict=True))

    def _failed(self, token: str, message: str) -> list[ResultRow]:
        variants = (FACTUAL, *(vid for vid, _ in self.variants))
        return [ResultRow(sample=token, variant=v, status=RunStatus.FAILED, error=message) for v in variants]

    def _compiled(self, base: Scene) -> tuple[dict[str, CompiledVariant], dict[str, str]]:
        """Every variant of the study on one factual Scene, or why it cannot be."""
        compiled: dict[str, CompiledVariant] = {}
        failed: dict[str, str] = {}
        for vid, variant in self.variants:
            try:
                compiled[vid] = compile_on(variant, base, self.dataset)
            except ScenarioError as exc:
                errors = [p for p in exc.problems if p.severity == "error"] or exc.problems
                failed[vid] = f"{len(errors)} problem(s): " + "; ".join(p.message for p in errors[:3])
        return compiled, failed

    def _rows(self, tokens: tuple[str, ...], wanted: tuple[int, ...]) -> list[list[ResultRow]]:
        start = time.perf_counter()
        bases: dict[str, Scene] = {}
        variants: dict[str, tuple[dict[str, CompiledVariant], dict[str, str]]] = {}
        lost: dict[str, str] = {}
        for token in tokens:
            try:
                bases[token] = self.dataset.scene(token)
            except UserError as exc:
                lost[token] = f"the sample cannot be extracted: {exc}"
                continue
            variants[token] = self._compiled(bases[token])
        out = []
        for index in wanted:
            t0 = time.perf_counter()
            predicted = self._predicted(index, bases, variants)
            rows: list[ResultRow] = []
            for token in tokens:
                if token in lost or isinstance(predicted[token], str):
                    rows += self._failed(token, lost.get(token) or predicted[token])
                    continue
                compiled, failed = variants[token]
                rows += self._scored(token, bases[token], compiled, failed, predicted[token])
            elapsed = time.perf_counter() - t0 + (t0 - start) / len(wanted)  # compiling shared out
            out.append([ResultRow(**{**r.__dict__, "seconds": elapsed / len(rows)}) for r in rows])
        return out

    def _predicted(self, index: int, bases: dict, variants: dict) -> dict[str, list | str]:
        """{token: [factual prediction, one per compiled variant]} of predictor `index`, the block in one
        call; where that fails, sample by sample, so one sample that cannot be predicted loses only itself
        ({token: why})."""
        if not bases:
            return {}
        predictor, seed = self.predictors[index], self.spec.model_seed
        try:
            paired = predict_factual_and_variants(
                predictor, bases, [c for t in bases for c in variants[t][0].values()], seed
            )
        except UserError as exc:
            if len(bases) == 1:
                return {token: f"cannot be predicted: {exc}" for token in bases}
            out: dict[str, list | str] = {}
            for token in bases:
                out.update(self._predicted(index, {token: bases[token]}, variants))
            return out
        found: dict[str, list | str] = {}
        rest = iter(paired.variants)
        for token in bases:
            found[token] = [paired.factual[token], *(next(rest) for _ in variants[token][0])]
        return found

    def _scored(
        self, token: str, base: Scene, compiled: dict, failed: dict, predictions: list
    ) -> list[ResultRow]:
        factual = scored(base, predictions[0], self.scorer)
        rows = [
            ResultRow(
                sample=token,
                variant=FACTUAL,
                status=RunStatus.OK,
                **_metrics(factual),
                route_change=0.0,
                end_lane_change=0.0,
                mass_moved=0.0,
            )
        ]
        by_id = dict(zip(compiled, predictions[1:], strict=True))
        summaries = {id(predictions[0]): factual}  # a Prediction shared by inputs of one graph is scored once
        for vid, _ in self.variants:
            if vid in failed:
                rows.append(ResultRow(sample=token, variant=vid, status=RunStatus.FAILED, error=failed[vid]))
                continue
            c, p = compiled[vid], by_id[vid]
            summary = summaries.get(id(p)) if _same_focal(c.scene, base) else None
            if summary is None:
                summary = summaries[id(p)] = scored(c.scene, p, self.scorer)
            d = diff(factual, summary, identical(predictions[0], p))
            rows.append(
                ResultRow(
                    sample=token,
                    variant=vid,
                    status=RunStatus.OK,
                    **_metrics(summary),
                    route_change=d.route_tv,
                    end_lane_change=d.end_lane_tv,
                    mass_moved=d.mass_moved,
                )
            )
        return rows
