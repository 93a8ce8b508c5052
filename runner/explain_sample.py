"""One sample's prediction explained, what `xhgp explain` runs: the explanation of the target mode (figure and
JSON), optionally every mode's, and the focal agent's next samples (the paper's Fig. 5), as one call.

    from runner.explain_sample import explain_sample
    done = explain_sample(model, nusc, token, "gnnexplainer", "best", seed=0, out=Path("outputs/explain"))
    done.explanation.relation_share(), done.written
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from xhgp.errors import UserError

if TYPE_CHECKING:
    from nuscenes import NuScenes

    from xhgp.data.nuscenes import SceneExtractor
    from xhgp.explain.explanation import Explanation
    from xhgp.model.xhgp import XHGP


@dataclass(frozen=True)
class SampleExplanation:
    """The target mode's explanation, every explanation written (the target's first), the files written
    (figures, then the JSON last)."""

    explanation: Explanation
    exported: list[dict]
    written: list[Path]


def explain_sample(
    model: XHGP,
    nusc: NuScenes,
    token: str,
    method: str,
    target: str,
    seed: int,
    out: Path,
    per_mode: bool = False,
    sequence: int = 0,
) -> SampleExplanation:
    """Explain `token`'s prediction by `method` for `target` ("best", "mode:K", ...), and write
    OUT/<token>-<method>-<target>.png and .json; `per_mode`: every mode with probability > 0 too;
    `sequence`: the focal agent's next `sequence` samples by gnnexplainer and attention."""
    from xhgp.data.nuscenes import SceneExtractor
    from xhgp.explain import FrozenSample, explain_frozen
    from xhgp.graph import build_heterograph
    from xhgp.viz.explanation_view import render_explanation, render_per_mode, render_sequence

    extractor = SceneExtractor(nusc)
    scene = extractor.scene(token)
    frozen = FrozenSample.of(model, scene, build_heterograph(scene), seed)
    scene = frozen.scene  # as the model read it: with its lane rules, the nodes it filled in are drawn
    try:
        explanation = explain_frozen(frozen, method, target, seed)
    except ValueError as exc:
        raise UserError(f"--target {target}: {exc}") from None
    out.mkdir(parents=True, exist_ok=True)
    stem = f"{token[:8]}-{method}-{target.replace(':', '_')}"
    mode = frozen.modes[explanation.details["mode"]].numpy()
    title = (
        f"{token[:8]}…  {method}, target {target} "
        f"(mode p = {explanation.details['probability']:.2f}, {explanation.seconds:.2f} s)"
    )
    written = [render_explanation(scene, explanation, mode, out / f"{stem}.png", title)]
    exported = [explanation.to_dict()]
    if per_mode:
        order = frozen.order.tolist()
        explained = [
            explain_frozen(frozen, method, f"mode:{k + 1}", seed)
            for k in range(len(order))
            if float(frozen.probabilities[order[k]]) > 0
        ]
        modes = frozen.modes[order[: len(explained)]].numpy()
        probs = frozen.probabilities[order[: len(explained)]].numpy()
        path = out / f"{token[:8]}-{method}-modes.png"
        written.append(
            render_per_mode(
                scene, explained, modes, probs, path, f"{token[:8]}…  {method}: every mode explained"
            )
        )
        exported += [e.to_dict() for e in explained]
    if sequence:
        rows, more = _sequence(model, nusc, extractor, token, sequence, target, seed)
        title = f"{token[:8]}…  {len(rows['gnnexplainer'])} consecutive samples, target {target}"
        written.append(render_sequence(rows, out / f"{token[:8]}-sequence.png", title))
        exported += more
    (out / f"{stem}.json").write_text(json.dumps(exported, indent=1, sort_keys=True))
    return SampleExplanation(explanation, exported, [*written, out / f"{stem}.json"])


def _sequence(
    model: XHGP, nusc: NuScenes, extractor: SceneExtractor, token: str, n: int, target: str, seed: int
) -> tuple[dict[str, list], list[dict]]:
    """Explanations of the focal agent at `n` consecutive samples from `token` (fewer where its track ends)."""
    from xhgp.explain import FrozenSample, explain_frozen
    from xhgp.graph import build_heterograph

    instance, sample = token.split("_")
    rows: dict[str, list] = {"gnnexplainer": [], "attention": []}
    exported = []
    while sample and len(rows["attention"]) < n:
        try:
            scene = extractor.scene(f"{instance}_{sample}")
        except (KeyError, ValueError, UserError):
            break  # the agent is not annotated there, or has no 6 s future
        frozen = FrozenSample.of(model, scene, build_heterograph(scene), seed)
        for m in rows:
            e = explain_frozen(frozen, m, target, seed)
            rows[m].append((frozen.scene, e, frozen.modes[e.details["mode"]].numpy()))  # as the model read it
            exported.append(e.to_dict())
        sample = nusc.get("sample", sample)["next"]
    return rows, exported
