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

    def evaluate(self, item: tuple[str, tuple[int, ...]]) -> list[tuple[int, list[ResultRow]]]:
        """A sample's rows for each predictor asked for (item: (token, predictor indices)) as (predictor
        index, rows), the rows the factual one first, then one per variant (failed ones included)."""
        token, wanted = item
        return list(zip(wanted, self._rows(token, tuple(wanted)), strict=True))

    def _failed(self, token: str, message: str) -> list[ResultRow]:
        variants = (FACTUAL, *(vid for vid, _ in self.variants))
        return [ResultRow(sample=token, variant=v, status=RunStatus.FAILED, error=message) for v in variants]

    def _rows(self, token: str, wanted: tuple[int, ...]) -> list[list[ResultRow]]:
        start = time.perf_counter()
        try:
            base = self.dataset.scene(token)
        except UserError as exc:
            return [self._failed(token, f"the sample cannot be extracted: {exc}") for _ in wanted]
        compiled: dict[str, CompiledVariant] = {}
        failed: dict[str, str] = {}
        for vid, variant in self.variants:
            try:
                compiled[vid] = compile_on(variant, base, self.dataset)
            except ScenarioError as exc:
                errors = [p for p in exc.problems if p.severity == "error"] or exc.problems
                failed[vid] = f"{len(errors)} problem(s): " + "; ".join(p.message for p in errors[:3])
        out = []
        for index in wanted:
            t0 = time.perf_counter()
            try:
                paired = predict_factual_and_variants(
                    self.predictors[index], {token: base}, list(compiled.values()), self.spec.model_seed
                )
                predictions = [paired.factual[token], *paired.variants]
            except UserError as exc:
                out.append(self._failed(token, f"cannot be predicted: {exc}"))
                continue
            rows = self._scored(token, base, compiled, failed, predictions)
            elapsed = time.perf_counter() - t0 + (t0 - start) / len(wanted)  # compiling shared out
            out.append([ResultRow(**{**r.__dict__, "seconds": elapsed / len(rows)}) for r in rows])
        return out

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
        for vid, _ in self.variants:
            if vid in failed:
                rows.append(ResultRow(sample=token, variant=vid, status=RunStatus.FAILED, error=failed[vid]))
                continue
            c, p = compiled[vid], by_id[vid]
            summary = scored(c.scene, p, self.scorer)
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
