"""Where the shared corpus of real captures and hydrodynamic output is: ``shared/corpus`` beside
the checkout (``../shared/corpus``), or ``$GATEWAY_CORPUS``. Tests read it in place, never copy
it into the repo, and skip what is absent."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

CORPUS = Path(os.environ.get("GATEWAY_CORPUS")
              or Path(__file__).resolve().parents[1].parent / "shared" / "corpus")


def corpus_file(name: str) -> Path:
    """The corpus file ``name`` (e.g. ``"mss/fpso.4"``), resolved; the test is skipped when it
    is absent."""
    p = (CORPUS / name).resolve()
    if not p.is_file():
        pytest.skip(f"corpus file {p} absent (set GATEWAY_CORPUS to the shared corpus folder)")
    return p
