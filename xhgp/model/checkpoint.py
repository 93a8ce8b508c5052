"""Saving and loading model checkpoints: plain tensors and primitives only, loaded with weights_only=True."""

from __future__ import annotations

from dataclasses import asdict, fields
from pathlib import Path

import torch

from xhgp.errors import UserError
from xhgp.model.checkpoint_files import (  # noqa: F401 - also served from here
    CHECKPOINT_DIR,
    SHIPPED_CHECKPOINT,
    _regular_file,
    path_exists,
    resolve_checkpoint,
    shipped_checkpoints,
)
from xhgp.model.config import ModelConfig
from xhgp.model.xhgp import XHGP

FORMAT = 1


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
    path = _regular_file(Path(path))
    try:
        record = torch.load(path, weights_only=True, map_location="cpu")
    except FileNotFoundError:
        raise UserError(f"checkpoint {path} not found") from None
    except Exception as exc:
        raise UserError(
            f"checkpoint {path} is unreadable or not a plain checkpoint ({type(exc).__name__}): "
            "retrain, or pass another --checkpoint"
        ) from None
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise UserError(
            f"checkpoint {path} has format {record.get('format') if isinstance(record, dict) else '?'}, "
            f"expected {FORMAT}"
        )
    config = _config_of(path, record)
    if expect is not None and config != expect:
        diff = {k: (v, getattr(expect, k)) for k, v in asdict(config).items() if getattr(expect, k) != v}
        raise UserError(f"checkpoint {path} was trained with another config: {diff} (checkpoint, asked)")
    state = record.get("state_dict")
    if not isinstance(state, dict) or not all(
        isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in state.items()
    ):
        raise UserError(
            f"checkpoint {path}: 'state_dict' is {type(state).__name__}, not a mapping of names to tensors; "
            "it is not a checkpoint of `xhgp train`"
        )
    bad = sorted(k for k, v in state.items() if v.is_floating_point() and not torch.isfinite(v).all())
    if bad:
        raise UserError(
            f"checkpoint {path}: NaN or infinite weights in {', '.join(bad[:5])}"
            f"{' ...' if len(bad) > 5 else ''}; the training diverged - use an earlier checkpoint"
        )
    model = XHGP(config)
    expected = model.state_dict()
    missing = sorted(set(expected) - set(state) - {k for k in expected if _legacy_key(k) in state})
    unexpected = sorted(k for k in set(state) - set(expected) if _legacy_key(k) is None)
    shapes = sorted(
        f"{k} {tuple(state[k].shape)} (the model wants {tuple(v.shape)})"
        for k, v in expected.items()
        if k in state and state[k].shape != v.shape
    )
    if missing or unexpected or shapes:
        parts = [
            f"missing {', '.join(missing[:5])}" if missing else "",
            f"unexpected {', '.join(unexpected[:5])}" if unexpected else "",
            f"other shapes: {', '.join(shapes[:3])}" if shapes else "",
        ]
        raise UserError(
            f"checkpoint {path} does not fit its model configuration: {'; '.join(p for p in parts if p)}"
        )
    try:
        model.load_state_dict(state)
    except RuntimeError as exc:
        raise UserError(
            f"checkpoint {path} does not fit the model: {' '.join(str(exc).split())[:300]}"
        ) from None
    return model.eval(), record


def export_checkpoint(src: str | Path, dst: str | Path, selected_by: str) -> None:
    """Write `src` (a `last.pt` or `best.pt` of `xhgp train`) as a checkpoint to ship: its weights, model and
    training configuration, its epoch and, as `best`, the logged row of that epoch - no optimiser, scheduler
    or generator state. selected_by: how that epoch was chosen, kept in the file."""
    model, record = load_checkpoint(src)
    epoch = record.get("epoch")  # xhgp train's loop index: its logged rows count epochs from 1
    logged = epoch + 1 if isinstance(epoch, int) else None
    rows = record.get("rows") or []
    row = next((r for r in rows if r.get("epoch") == logged), None) or record.get("best")
    if not isinstance(row, dict) or row.get("epoch") != logged:
        raise UserError(
            f"checkpoint {src} has no logged row for its epoch {logged}: export a last.pt or best.pt"
        )
    save_checkpoint(
        Path(dst),
        model,
        epoch=epoch,
        best=row,
        train_config=record.get("train_config"),
        selected_by=selected_by,
    )


MAX_PARAMETERS = 50_000_000  # far above any XHGP (the shipped one has 169,258); guards against absurd configs


def _config_of(path: Path, record: dict) -> ModelConfig:
    raw = record.get("model_config")
    if not isinstance(raw, dict):
        raise UserError(
            f"checkpoint {path} has no model configuration ('model_config' is "
            f"{type(raw).__name__}); it is not a checkpoint of `xhgp train`"
        )
    known = {f.name: f for f in fields(ModelConfig)}
    unknown = sorted(set(raw) - set(known))
    if unknown:
        raise UserError(f"checkpoint {path}: unknown model settings {unknown} (made by another version?)")
    for name, value in raw.items():
        default = getattr(ModelConfig(), name)
        if type(value) is not type(default):
            raise UserError(
                f"checkpoint {path}: model setting {name} is {value!r}, expected a {type(default).__name__}"
            )
    try:
        config = ModelConfig(**raw)
    except ValueError as exc:
        raise UserError(f"checkpoint {path}: its model configuration is invalid ({exc})") from None
    h, p = config.hidden, config.path_attention
    estimate = 60 * h * h + 8 * p * p + 400 * h  # the model's size grows with these squares
    if estimate > MAX_PARAMETERS or config.samples_eval > 100_000 or config.max_steps > 1000:
        raise UserError(
            f"checkpoint {path}: its model configuration is implausibly large (hidden {h}, path_attention "
            f"{p}, samples_eval {config.samples_eval}); it is not a checkpoint of this project"
        )
    return config


def _legacy_key(key: str) -> str | None:
    """Checkpoints of the GRUCell encoders name `...gru.weight_ih_l0` as `...cell.weight_ih`."""
    if ".gru." in key and key.endswith("_l0"):
        return key.replace(".gru.", ".cell.")[: -len("_l0")]
    if ".cell." in key:
        return key.replace(".cell.", ".gru.") + "_l0"
    return None
