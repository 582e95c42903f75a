"""What the report tests share: runs to report on, and reading a page's embedded data back."""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import numpy as np

from blocks.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
FIGURE1 = ROOT / "diagrams" / "figure1.yaml"


def run(*argv: object) -> int:
    """``blocks ARGV...``, its exit code."""
    return main([str(a) for a in argv])


def page_data(html: str) -> dict:
    """The JSON the page's script reads (signals, times, stop)."""
    pattern = r'<script type="application/json" id="report-data">(.*?)</script>'
    match = re.search(pattern, html, re.S)
    assert match, "the page has no data element"
    return json.loads(match.group(1))


def decode(text: str) -> np.ndarray:
    """A base64 float64 array of the page, as the page's script decodes it."""
    return np.frombuffer(base64.b64decode(text), dtype="<f8")
