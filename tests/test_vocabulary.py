"""One spelling per env, method and flag (issue 40, item 3): no tracked file uses the old ones.

Searched: every file git tracks, except the historical records (docs/results/, docs/journal/, CHANGELOG.md) and
this test. A line that says "deprecated", or one that `ALIASES` names, is the code (or the note) that keeps an
old spelling working for one release; a path into docs/results/ names a historical record. The golden metric
files are named `her-demos-<env>.csv` on disk, so their ids stay in tests/golden/.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OLD = {
    "fetch_pick_and_place": "fetch-pick-and-place",
    "fetch_slide/": "fetch-slide/",
    "pyflags_reach/": "pyflags-reach/",
    r"\b(PyFlags|PyFlagsReach|PyFlagsReference|FetchPickAndPlace|FetchSlide)-v0\b": "jaxphase/<env name>-v0",
    "her-demos": "her_demos (the method) or HER + demos (its display name)",
    r"HER\+demos": "HER + demos",
    r"--task\b": "--env",
    r"--env[ =][\"']?(pick-and-place|slide)\b": "--env fetch-pick-and-place | fetch-slide",
    r"bench sweep --config": "bench sweep CONFIG (positional)",
}
HISTORY = ("docs/results/", "docs/journal/", "CHANGELOG.md", "tests/test_vocabulary.py")
# per file, substrings that mark a line as the alias code of an old spelling (beside lines saying "deprecated")
ALIASES = {"jaxphase/config.py": ("RENAMED_PRESET_DIRS = ", "(configs/fetch_slide/)"),
           "tests/test_config_paths.py": ("fetch_slide/",),  # the test of the old folder names' alias
           "tests/golden/write_metrics.py": ("FOLDERS_BEFORE = ",)}  # the folder names of the fixtures' commit
RECORDS = re.compile(r"docs/results/\S*")  # a path of a historical record keeps its name
GOLDEN_IDS = re.compile(r"her-demos-(pyflags|fetch-pick-and-place)\b")  # tests/golden/metrics/<id>.csv


def _tracked() -> list[str]:
    done = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z"], capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip("not a git checkout")
    return [p for p in done.stdout.split("\0") if p and not p.startswith(HISTORY)]


def offending_lines() -> list[str]:
    """`path:line: text (use ...)` for every line of a tracked file that uses an old spelling."""
    patterns = [(re.compile(p), new) for p, new in OLD.items()]
    out = []
    for rel in _tracked():
        path = ROOT / rel
        if not path.is_file():
            continue  # deleted in the working tree, not yet committed
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue  # a figure, an archive
        for number, line in enumerate(text.splitlines(), 1):
            if "deprecat" in line.lower() or any(a in line for a in ALIASES.get(rel, ())):
                continue
            line = RECORDS.sub("", line)
            if rel.startswith("tests/golden/"):
                line = GOLDEN_IDS.sub("", line)
            for pattern, new in patterns:
                if pattern.search(line):
                    out.append(f"{rel}:{number}: {line.strip()[:160]}  (use {new})")
    return out


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_no_tracked_file_uses_an_old_spelling():
    offenders = offending_lines()
    assert offenders == [], "old spellings:\n" + "\n".join(offenders)


def test_the_row_names_of_the_baselines_are_their_methods_display_names():
    from jaxphase import method_record
    from jaxphase.reproduce import fetch_reward, pyflags_temporal

    shown = {r.name: r.display for r in method_record.records()}
    assert shown["her_demos"] == "HER + demos" and shown["temporal"] == "TP" and shown["reward"] == "RP"
    for name in ("her_demos", "sail", "rnd", "ppo"):
        assert shown[name] in pyflags_temporal.METHODS and shown[name] in fetch_reward.METHODS
