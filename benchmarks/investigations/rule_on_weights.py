"""A checkpoint's weights under its own model config with some fields changed, written as a new checkpoint:
how a rule with no weights of its own (a leader decoder's `follow: queue`, `yielding_resume: accelerate`,
`leader_waits_for_walkers: true`) is measured on a trained cell with no training.

    python benchmarks/investigations/rule_on_weights.py outputs/yielding-until-clear-queue-then-stop-head/best.pt \
        outputs/yielding-queue-stop-head-walkers-wait-zero-shot/best.pt leader_waits_for_walkers=true

Every value is read as YAML (`true`, `2.5`, `queue`). The weights must fit the changed config exactly (a
field that adds a head is a fine-tune's business: `xhgp train` with `init_checkpoint`).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import yaml

from xhgp.errors import UserError
from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint, save_checkpoint
from xhgp.model.xhgp import XHGP


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("source", help="a checkpoint file or a shipped checkpoint's name")
    parser.add_argument("out", type=Path, help="the checkpoint to write")
    parser.add_argument("changes", nargs="+", metavar="FIELD=VALUE", help="model config fields to change")
    args = parser.parse_args()
    changes = {}
    for change in args.changes:
        field, sep, value = change.partition("=")
        if not sep:
            parser.error(f"{change!r} is not FIELD=VALUE")
        changes[field] = yaml.safe_load(value)
    try:
        model, _ = load_checkpoint(resolve_checkpoint(args.source))
    except UserError as exc:
        parser.error(str(exc))
    unknown = set(changes) - {f.name for f in dataclasses.fields(model.config)}
    if unknown:
        parser.error(f"no model config field {', '.join(sorted(unknown))}")
    try:
        changed = XHGP(dataclasses.replace(model.config, **changes))
    except ValueError as exc:
        parser.error(f"the changed config is refused: {exc}")
    missing, unexpected = changed.load_state_dict(model.state_dict(), strict=False)
    if missing or unexpected:
        parser.error(
            f"the weights do not fit the changed config (missing {len(missing)}, unexpected {len(unexpected)}: "
            f"{', '.join([*missing, *unexpected][:3])}): a field that adds or drops a head needs a fine-tune"
        )
    save_checkpoint(args.out, changed)
    print(f"wrote {args.out}: the weights of {args.source} with {changes}")


if __name__ == "__main__":
    main()
