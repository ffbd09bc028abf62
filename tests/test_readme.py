"""The README cannot go stale: its results table is the one docs/readme_table.py builds from the committed
results JSONs, every other number in its prose is one of those JSONs' values (as printed, rounded) or on the
short allow-list below, the text before Quickstart stays short, and every relative link exists.

Standard library only (no JAX import): it reads files and runs in well under a second."""

from __future__ import annotations

import importlib.util
import json
import math
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RESULTS = ROOT / "docs" / "results"

_spec = importlib.util.spec_from_file_location("readme_table", ROOT / "docs" / "readme_table.py")
readme_table = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(readme_table)

# Numbers the prose may hold that are not results, each with its reason. Keep this list tiny.
ALLOWED = {
    "2023": "the paper's year (ICAPS 2023)",
}
# The measured suite time: a colleague fills in the placeholder with a duration ("11 min", "11 min 20 s").
SUITE_TIME = re.compile(r"\b(?:SUITE_TIME|\d+(?:\.\d+)? min(?:utes)?(?: \d+ s)?)(?= on 2 cores)")
MAX_WORDS_BEFORE_QUICKSTART = 120
NUMBER = re.compile(r"(?<![\w.])([+\-−]?)(\d[\d,]*(?:\.\d+)?)([kM](?![\w]))?")


def _text() -> str:
    return README.read_text()


def _python_versions() -> set[str]:
    """The Python minor versions pyproject.toml's requires-python accepts (">=3.11,<3.13": 3.11, 3.12)."""
    spec = re.search(r'requires-python\s*=\s*"([^"]+)"', (ROOT / "pyproject.toml").read_text()).group(1)
    low = re.search(r">=\s*3\.(\d+)", spec)
    high = re.search(r"<\s*3\.(\d+)", spec)
    assert low and high, spec
    return {f"3.{minor}" for minor in range(int(low.group(1)), int(high.group(1)))}


def _json_values() -> list[float]:
    """The numbers prose may cite: every finite scalar of the results JSONs the README's table is built from
    (the current results; dated runs and pilots belong in docs/results.md and docs/journal/), and the
    per-seed values (flat lists under a key ending in `_per_seed`). Curves and other lists are left out, so
    that a stale figure is less likely to match one of their thousands of points by chance."""
    values: list[float] = []

    def walk(x, key: str = ""):
        if isinstance(x, bool):
            return
        if isinstance(x, (int, float)):
            if math.isfinite(x):
                values.append(float(x))
        elif isinstance(x, dict):
            for k, v in x.items():
                walk(v, k)
        elif isinstance(x, list) and key.endswith("_per_seed"):
            for v in x:
                if not isinstance(v, list):
                    walk(v, key)

    for name in dict.fromkeys(row[0] for row in readme_table.ROWS):
        walk(json.loads((RESULTS / name).read_text()))
    return values


def _prose(text: str) -> str:
    """The README without the generated block, code blocks, inline code, HTML comments, link targets and the
    measured suite time: what a person writes and may let go stale."""
    start = text.index(readme_table.BEGIN)
    end = text.index(readme_table.END) + len(readme_table.END)
    text = text[:start] + text[end:]
    text = re.sub(r"```.*?```", " ", text, flags=re.S)
    text = re.sub(r"<!--.*?-->", " ", text, flags=re.S)
    text = re.sub(r"`[^`]*`", " ", text)
    text = re.sub(r"\]\([^)]*\)", "]", text)
    return SUITE_TIME.sub(" ", text)


def _matches(token: str, sign: str, scale: str | None, values: list[float]) -> bool:
    """Whether a printed number is one of `values` rounded as printed (as many decimals; "4.0M" in millions,
    "307k" in thousands). A signed number ("+0.071", "-0.874") must match with its sign; an unsigned one
    matches a value of either sign (a difference, a magnitude)."""
    number = token.rstrip(",").replace(",", "")
    decimals = len(number.split(".")[1]) if "." in number else 0
    factor = {"k": 1e3, "M": 1e6}.get(scale or "", 1.0)
    signed = format(-float(number) if sign in ("-", "−") else float(number), f".{decimals}f")
    for v in values:
        if sign and format(v / factor, f".{decimals}f") == signed:
            return True
        if not sign and format(abs(v) / factor, f".{decimals}f") == number:
            return True
    return False


def test_results_block_is_the_generated_table():
    assert readme_table.block(_text()) == readme_table.table(), (
        "README's results table differs from the committed JSONs: run `python docs/readme_table.py --write`")


def test_every_number_in_the_prose_is_a_result_or_allowed():
    values = _json_values()
    allowed = set(ALLOWED) | _python_versions()
    stray = []
    for m in NUMBER.finditer(_prose(_text())):
        sign, token, scale = m.group(1), m.group(2).rstrip(","), m.group(3)
        if token in allowed or _matches(token, sign, scale, values):
            continue
        stray.append(m.group(0))
    assert not stray, f"numbers in README prose not found in docs/results/*.json nor allowed: {stray}"


def test_suite_time_is_the_placeholder_or_a_duration():
    quickstart = _text().split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    assert len(SUITE_TIME.findall(quickstart)) == 1, "Quickstart says the suite's time: 'SUITE_TIME on 2 cores'"


def test_at_most_120_words_before_quickstart():
    head = _text().split("## Quickstart", 1)[0]
    head = re.sub(r"<!--.*?-->", " ", head, flags=re.S)
    head = re.sub(r"\]\([^)]*\)", "]", head)
    words = re.findall(r"[\w][\w'’.\-/+]*", head)
    assert len(words) <= MAX_WORDS_BEFORE_QUICKSTART, len(words)


def test_has_a_results_table_and_the_headline_figure():
    block = readme_table.block(_text())
    lines = block.splitlines()
    assert lines[0].startswith("| ") and re.fullmatch(r"\|(---\|)+", lines[1]), lines[:2]
    assert len([ln for ln in lines if ln.startswith("| ")]) > 5
    images = re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", _text())
    assert "docs/results/pyflags-temporal.png" in images


def test_relative_links_and_images_exist():
    targets = re.findall(r"\]\(([^)\s]+)\)", _text()) + re.findall(r'<img[^>]+src="([^"]+)"', _text())
    missing = []
    for target in targets:
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue
        if not (ROOT / target.split("#", 1)[0]).exists():
            missing.append(target)
    assert targets and not missing, missing


@pytest.mark.parametrize("text, ok", [("+0.071", True), ("-0.071", False), ("0.505", True), ("4.0M", True),
                                      ("0.5051", False), ("307,200", True)])
def test_the_number_check_itself(text, ok):
    values = [0.0712890625, 0.5047656148672104, 4014080.0, 307200.0]
    m = NUMBER.fullmatch(text)
    assert _matches(m.group(2), m.group(1), m.group(3), values) is ok
