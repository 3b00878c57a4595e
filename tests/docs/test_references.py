"""No file tracked in the repository refers to a file that is not in it.

The design notes the project was built from live outside the repository; the documentation in
``docs/`` replaces them. A reference to one of them, or to the folder beside the clone, is a
dead link for every reader of the repository. The scanner is first shown to find a planted
reference and to leave alone the report's own ``report.md``.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

#: names of the notes outside the repository (spelled in pieces so this file does not match itself)
_NOTES = ("MODEL", "CONTROLLER", "BASELINES", "REPORT", "STYLE", "ARCHITECTURE")
PATTERN = re.compile(rb"\b(?:" + b"|".join(n.encode() for n in _NOTES) + rb")\.md\b|\.\./" + b"shared")


def outside_references(name: str, data: bytes) -> list[str]:
    """``file:line: text`` of every reference to a file outside the repository in ``data``."""
    hits = []
    for number, line in enumerate(data.splitlines(), 1):
        if PATTERN.search(line):
            hits.append(f"{name}:{number}: {line.decode('utf-8', 'replace').strip()[:120]}")
    return hits


def test_scanner_finds_a_planted_reference_and_nothing_else():
    planted = b"see " + b"MODEL" + b".md section 6\nreports/paper/report.md\nREPORTS.md\n" + b"../" + b"shared/x"
    hits = outside_references("planted.txt", planted)
    assert [h.split(":")[1] for h in hits] == ["1", "4"]


def test_no_tracked_file_refers_outside_the_repository():
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    hits = []
    for name in filter(None, files.decode().split("\0")):
        path = ROOT / name
        if path.is_file():
            hits += outside_references(name, path.read_bytes())
    assert not hits, f"{len(hits)} references to files outside the repository:\n" + "\n".join(hits)
