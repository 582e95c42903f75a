"""What the report tests share: runs to report on, and reading a page's embedded data back."""

from __future__ import annotations

import base64
import hashlib
import json
import re
from html.parser import HTMLParser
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


def check_policy(html: str) -> None:
    """The page refers to no other file or address, and its policy runs only its own two
    scripts, by their hashes: no inline handler, form or base address."""
    assert not re.search(r"<(script|img|link|iframe)[^>]+(src|href)=\"(?!data:)", html)
    assert "<link" not in html
    csp = re.search(r'http-equiv="Content-Security-Policy" content="([^"]+)"', html).group(1)
    directives = dict(d.strip().split(" ", 1) for d in csp.split(";"))
    scripts = re.findall(r"<script>(.*?)</script>", html, re.S)  # the ones that run
    assert len(scripts) == 2
    hashes = {
        "'sha256-" + base64.b64encode(hashlib.sha256(s.encode()).digest()).decode() + "'"
        for s in scripts
    }
    assert set(directives["script-src"].split()) == hashes
    assert directives["script-src-attr"] == "'none'"
    assert directives["default-src"] == "'none'" and directives["img-src"] == "data:"
    assert directives["form-action"] == "'none'" and directives["base-uri"] == "'none'"
    assert "unsafe-inline" not in directives["script-src"]
    assert not handler_attributes(html)


def handler_attributes(html: str) -> list[str]:
    """The elements of ``html`` with an event handler attribute (``onclick=``), as parsed."""
    found: list[str] = []

    class Parser(HTMLParser):
        def handle_starttag(self, tag, attrs):
            found.extend(f"<{tag} {name}>" for name, _ in attrs if name.startswith("on"))

    Parser().feed(html)
    return found
