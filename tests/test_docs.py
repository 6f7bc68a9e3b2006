"""The repository carries its own specification: every section (§) and quirk id the code
cites is a heading or label of docs/algorithm.md, and no shipped file points outside the
repository for it."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SPEC = REPO / "docs" / "algorithm.md"
SECTION = re.compile(r"§(\d+(?:\.\d+)*)")
QUIRK = re.compile(r"\bQ(\d+)\b")


def _code() -> dict[Path, str]:
    return {p: p.read_text() for p in sorted((REPO / "pipeline").rglob("*.py"))}


def _spec_ids() -> tuple[set[str], set[str]]:
    """(section numbers of the spec's headings, quirk ids of its labels)."""
    text = SPEC.read_text()
    sections = set(re.findall(r"^#{2,4} (\d+(?:\.\d+)*)\.? ", text, flags=re.M))
    quirks = set(re.findall(r"\*\*Q(\d+)\b", text)) | set(re.findall(r"^#+ Q(\d+)\b", text, re.M))
    return sections, quirks


def test_every_cited_section_and_quirk_is_in_the_specification():
    sections, quirks = _spec_ids()
    missing = []
    for path, text in _code().items():
        for s in SECTION.findall(text):
            if s not in sections:
                missing.append(f"{path.relative_to(REPO)}: §{s}")
        for q in QUIRK.findall(text):
            if q not in quirks:
                missing.append(f"{path.relative_to(REPO)}: Q{q}")
    assert not missing, missing
    assert {"1", "5.8", "8", "12"} <= sections and len(quirks) >= 20  # the check sees them


def test_no_citation_points_outside_the_repository():
    outside = ("hlp-reference.md", "sto-notes.md", "../shared/docs")
    offenders = [
        f"{p.relative_to(REPO)}: {o}"
        for p in [*(REPO / "pipeline").rglob("*.py"), *(REPO / "docs").glob("*.md")]
        for o in outside
        if o in p.read_text()
    ]
    assert not offenders, offenders


SHIPPED = [
    REPO / "README.md",
    *(REPO / "docs").glob("*.md"),
    *(REPO / "reports").rglob("*.md"),
    *(REPO / "pipeline").rglob("*.py"),
]
PROCESS = re.compile(
    r"\bissues?\b|\btickets?\b|\b(?:this|a|the|earlier|previous|next) session\b"
    r"|targets? (?:met|missed|is missed|are missed)|\bwanted\b"
    r"|\b\d[\d.,]*[ -]?(?:s|ms|min|minutes?|h|hours?|points?)[ -]target\b"
    r"|\(target:? *[<>=\d]|\btarget [<>=≤≥]+ ?\d|ratio [\d.]+ to the",
    re.IGNORECASE,
)


def test_shipped_text_speaks_of_the_product():
    """No report, doc or code names an issue, a ticket or a goal it was built to meet (the
    reach target, the object, is a word of the product and stays)."""
    found = []
    for path in SHIPPED:
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if PROCESS.search(line):
                found.append(f"{path.relative_to(REPO)}:{n}: {line.strip()[:90]}")
    assert not found, found


def test_no_test_imports_another_test_module():
    offenders = []
    for path in (REPO / "tests").glob("test_*.py"):
        for name in re.findall(r"^\s*(?:from|import) (tests\.\w+)", path.read_text(), re.M):
            if name != "tests.helpers":
                offenders.append(f"{path.name}: {name}")
    assert not offenders, offenders
