"""The learned perception's weights on disk: a folder, its card, and a hash check on load.

A weights folder holds ``detector.pt`` and ``verifier.pt`` (``torch.save`` of the networks'
state dicts) and ``card.json``, the model card's data: the sha256 of each file, the
training data (suite, frame count), the command, the commit and the metrics. The shipped
folder is ``consistnav_bt/stack/perception/weights/`` (in the wheel, beside ``MODEL_CARD.md``).

Loading checks before it trusts: :func:`check_weights` (no torch needed) reads the card and
compares each file's sha256 with it, so a missing, truncated or replaced file is one line::

    .../weights/detector.pt: error[bad-weights]: sha256 mismatch with card.json (the file is corrupt or was replaced); reinstall consistnav-bt or retrain with 'consistnav-bt perception train'

:func:`load_networks` then builds the networks and loads the state dicts
(``weights_only=True``: a weights file cannot run code), cached per process and folder.
"""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

from consistnav_bt.errors import InputError

#: The shipped weights.
SHIPPED = Path(__file__).resolve().parents[1] / "weights"
#: The networks' files, by kind.
FILES = {"detector": "detector.pt", "verifier": "verifier.pt"}
_FIX = "reinstall consistnav-bt or retrain with 'consistnav-bt perception train'"


class WeightsError(InputError):
    """A missing, unreadable or corrupt weights file or card (``bad-weights``), one line."""

    def __init__(self, message: str, file: str | Path):
        super().__init__(message, str(file), code="bad-weights")


def sha256(path: str | Path) -> str:
    """The file's sha256, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def read_card(folder: str | Path | None = None) -> dict:
    """The folder's ``card.json`` (default: the shipped weights), checked to be a card."""
    folder = Path(folder) if folder is not None else SHIPPED
    path = folder / "card.json"
    if not path.is_file():
        raise WeightsError(f"no model card here (card.json is missing); {_FIX}", path)
    try:
        card = json.loads(path.read_text())
        files = card["files"]
        if not all(isinstance(files[k]["sha256"], str) for k in FILES):
            raise TypeError("sha256")
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise WeightsError(f"not a model card ({type(exc).__name__}: {exc}); {_FIX}", path) from None
    return card


def check_weights(folder: str | Path | None = None) -> dict:
    """The card, once every weights file exists and matches its sha256 (else one line)."""
    folder = Path(folder) if folder is not None else SHIPPED
    card = read_card(folder)
    for kind, name in FILES.items():
        path = folder / name
        if not path.is_file():
            raise WeightsError(f"the {kind} weights file is missing; {_FIX}", path)
        if sha256(path) != card["files"][kind]["sha256"]:
            raise WeightsError(f"sha256 mismatch with card.json (the file is corrupt or was "
                               f"replaced); {_FIX}", path)
    return card


@functools.lru_cache(maxsize=2)
def load_networks(folder: str | None = None):
    """``(detector, verifier, card)``: the checked weights loaded, in eval mode (cached),
    batch norms folded into the convolutions and in channels-last layout (inference only)."""
    import torch

    from consistnav_bt.stack.perception.learned.models import build, fold_batch_norms

    root = Path(folder) if folder is not None else SHIPPED
    card = check_weights(root)
    nets = []
    for kind, name in FILES.items():
        net = build(kind)
        try:
            state = torch.load(root / name, map_location="cpu", weights_only=True)
            net.load_state_dict(state)
        except Exception as exc:  # noqa: BLE001 - a file that passed the hash but does not load
            raise WeightsError(f"cannot load the {kind} weights ({type(exc).__name__}); {_FIX}",
                               root / name) from None
        nets.append(fold_batch_norms(net.eval()).to(memory_format=torch.channels_last))
    return nets[0], nets[1], card
