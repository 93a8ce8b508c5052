"""`xhgp explain`: explain one sample's prediction (figures and JSON), or score the methods over a split."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from xhgp.cli.common import (
    add_checkpoint_arg,
    add_data_args,
    add_quiet_arg,
    add_seed_arg,
    add_token_arg,
    check_token,
    non_negative_int,
    positive_int,
)
from xhgp.errors import UserError
from xhgp.names import EXPLANATION_METHODS

if TYPE_CHECKING:
    from nuscenes import NuScenes

    from xhgp.model.xhgp import XHGP

DESCRIPTION = """\
Which edges of a sample's heterograph its prediction depends on, by three methods:
  attention     the model's own object- and type-level attention, propagated back from the read-out
                (the focal agent and, through the path attention, the lanes of the sampled traversals)
  gnnexplainer  PyG's GNNExplainer: soft edge masks optimised to keep the target, the decoder held fixed
  ig            Integrated Gradients (Captum) over one weight per edge, from no message to the full graph
Targets: best (the most probable mode), mode:K (the K-th most probable), minade (the mode closest to the
recorded future), route or route:LANE (the probability of the most sampled traversal, through LANE).

  xhgp explain --token T [--method M] [--target X]   figure + JSON of one explanation
  xhgp explain --token T --sequence 4                 the paper's Fig. 5: gnnexplainer over attention, 4 samples
  xhgp explain --token T --per-mode                   the paper's Fig. 6: every mode explained
  xhgp explain eval --split mini_val --limit 50       the paper's Table 2 (Fidelity+, Fidelity-, Sparsity)
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "explain",
        help="explain a prediction (attention, GNNExplainer, IG) or score the methods (eval)",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "action",
        nargs="?",
        choices=("sample", "eval"),
        default="sample",
        help="sample (default): explain --token; eval: Table 2 over --split",
    )
    add_data_args(p)
    add_token_arg(p)
    add_checkpoint_arg(p)
    add_seed_arg(p)
    p.add_argument(
        "--method",
        default=None,
        choices=EXPLANATION_METHODS,
        help="explanation method (default gnnexplainer; eval runs all three unless given)",
    )
    p.add_argument("--target", default="best", help="best (default), mode:K, minade, route or route:LANE")
    p.add_argument(
        "--sequence",
        type=non_negative_int,
        default=0,
        help="also draw N consecutive samples of the focal agent's scene, gnnexplainer over attention (Fig. 5)",
    )
    p.add_argument("--per-mode", action="store_true", help="also explain and draw every mode (Fig. 6)")
    p.add_argument("--split", default=None, help="eval: the split to score (e.g. mini_val, val)")
    p.add_argument("--limit", type=positive_int, default=None, help="eval: only the split's first N samples")
    p.add_argument(
        "--stride",
        type=positive_int,
        default=1,
        help="eval: every K-th sample of the split (a spread-out subset of a large split)",
    )
    p.add_argument(
        "--out", type=Path, default=Path("outputs/explain"), help="output directory (default outputs/explain)"
    )
    add_quiet_arg(p)
    p.set_defaults(func=cmd_explain)


def cmd_explain(args: argparse.Namespace) -> int:
    from xhgp.data.dataset import open_nuscenes
    from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint

    model, _ = load_checkpoint(resolve_checkpoint(args.checkpoint))
    nusc = open_nuscenes(args.dataroot, args.version)
    if args.action == "eval":
        return _eval(args, model, nusc)
    return _sample(args, model, nusc)


def _sample(args: argparse.Namespace, model: XHGP, nusc: NuScenes) -> int:
    from runner.explain_sample import explain_sample
    from xhgp.viz.scene_picker import pick_token

    args.method = args.method or "gnnexplainer"
    token = args.token or pick_token(nusc)
    check_token(nusc, token)
    done = explain_sample(
        model, nusc, token, args.method, args.target, args.seed, args.out, args.per_mode, args.sequence
    )
    explanation = done.explanation
    top = [
        f"{r}:{s[:8]}->{d[:12]} {v:.2f}"
        for r, e in explanation.edges.items()
        for s, d, v in e.top(2)
        if v > 0
    ]
    print(f"wrote {', '.join(str(p) for p in done.written[:-1])} and {done.written[-1]}")
    print(
        f"{args.method} in {explanation.seconds:.2f} s; relation shares "
        + ", ".join(
            f"{r} {v:.2f}" for r, v in sorted(explanation.relation_share().items(), key=lambda kv: -kv[1])
        )
        + f"; top edges {'; '.join(top[:6])}"
    )
    if "in_the_way" in explanation.details:
        print(in_the_way_line(explanation.details["in_the_way"]))
    return 0


def in_the_way_line(leader: dict | None) -> str:
    """The line `xhgp explain` prints of the agent in the way of the explained mode (`ModeLeader` as a dict;
    None: nobody)."""
    if leader is None:
        return "in the way of the explained mode: nothing"
    parts = [
        f"{leader['agent']} ({leader['gap_m']:.1f} m ahead along the path at {leader['speed_mps']:.1f} m/s, "
        f"for {leader['share']:.0%} of the mode's samples)"
    ]
    if leader.get("acceleration_mps2"):
        parts.append(f", predicted to change speed at {leader['acceleration_mps2']:+.1f} m/s^2")
    if leader.get("binding_agent"):
        parts.append(f"; it brakes for {leader['binding_agent']} too")
    if leader.get("queue_agent"):
        parts.append(f"; it stays behind {leader['queue_agent']}, standing at the end of the queue")
    if leader.get("walker_agent"):
        parts.append(f"; its leader has {leader['walker_agent']} walking across beyond it")
    return "in the way of the explained mode: " + "".join(parts)


def _eval(args: argparse.Namespace, model: XHGP, nusc: NuScenes) -> int:
    from xhgp.data.cache import load_scenes
    from xhgp.explain.evaluation import evaluate_explanations, table_markdown

    if not args.split:
        raise UserError("explain eval needs --split (e.g. mini_val on the demo, val on a full town)")
    if args.stride < 1:
        raise UserError("--stride must be at least 1")
    scenes = load_scenes(nusc, args.split, limit=args.limit, progress=not args.quiet)[:: args.stride]
    if not scenes:
        raise UserError(f"--split {args.split}: no samples")
    methods = [args.method] if args.method else ["attention", "gnnexplainer", "ig"]
    results = evaluate_explanations(model, scenes, methods, args.target, args.seed, progress=not args.quiet)
    split = args.split + (f", every {args.stride}th sample" if args.stride > 1 else "")
    text = table_markdown(results, split, len(scenes))
    print(text, end="")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "table2.md").write_text(text)
    (args.out / "table2.json").write_text(
        json.dumps(
            {
                "split": args.split,
                "stride": args.stride,
                "samples": len(scenes),
                "target": args.target,
                "seed": args.seed,
                "methods": [r.to_dict() for r in results.values()],
            },
            indent=1,
        )
    )
    print(f"wrote {args.out / 'table2.md'} and {args.out / 'table2.json'}")
    return 0
