"""Saving and loading model checkpoints: plain tensors and primitives only, loaded with weights_only=True."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import torch

from xhgp.errors import UserError
from xhgp.model.config import ModelConfig
from xhgp.model.xhgp import XHGP

FORMAT = 1
SHIPPED_CHECKPOINT = Path(__file__).resolve().parent / "checkpoints" / "xhgp-town.pt"


def resolve_checkpoint(path: Path | None) -> Path:
    """`path`, or the shipped checkpoint when None (a clear error if there is none yet)."""
    if path is not None:
        return Path(path)
    if not SHIPPED_CHECKPOINT.is_file():
        raise UserError(
            f"no shipped checkpoint at {SHIPPED_CHECKPOINT}: pass --checkpoint (see configs/ and xhgp train)"
        )
    return SHIPPED_CHECKPOINT


def save_checkpoint(path: Path, model: XHGP, **extra) -> None:
    """Atomically write {'format', 'model_config', 'state_dict', **extra} (extra: optimiser state, epoch, ...)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(
        {"format": FORMAT, "model_config": asdict(model.config), "state_dict": model.state_dict(), **extra},
        tmp,
    )
    tmp.replace(path)


def load_checkpoint(path: str | Path, expect: ModelConfig | None = None) -> tuple[XHGP, dict]:
    """The model of a checkpoint and the whole record; a different `expect`ed config is a clear error."""
    path = Path(path)
    try:
        record = torch.load(path, weights_only=True, map_location="cpu")
    except FileNotFoundError:
        raise UserError(f"checkpoint {path} not found") from None
    except Exception as exc:
        raise UserError(f"checkpoint {path} is unreadable or not a plain checkpoint ({type(exc).__name__}): "
                        "retrain, or pass another --checkpoint") from None  # fmt: skip
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise UserError(f"checkpoint {path} has format {record.get('format') if isinstance(record, dict) else '?'}, "
                        f"expected {FORMAT}")  # fmt: skip
    try:
        config = ModelConfig(**record["model_config"])
    except (TypeError, ValueError) as exc:
        raise UserError(f"checkpoint {path} was made with another model configuration ({exc})") from None
    if expect is not None and config != expect:
        diff = {k: (v, getattr(expect, k)) for k, v in asdict(config).items() if getattr(expect, k) != v}
        raise UserError(f"checkpoint {path} was trained with another config: {diff} (checkpoint, asked)")
    model = XHGP(config)
    try:
        model.load_state_dict(record["state_dict"])
    except RuntimeError as exc:
        raise UserError(f"checkpoint {path} does not fit the model: {str(exc).splitlines()[0]}") from None
    return model.eval(), record
