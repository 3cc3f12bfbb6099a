"""Every commit or tag the README, the changelog and the docs name exists; none of them names an issue number."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
# A commit hash: 7-40 hex digits with at least one digit and one letter (plain numbers and words are not hashes).
# Numbers in exponent notation ("1e999999999") are not hashes either.
HASH = re.compile(
    r"(?<![0-9A-Za-z_.-])(?![0-9]+e[0-9]+(?![0-9A-Za-z_-]))(?=[0-9a-f]*[0-9])(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}(?![0-9A-Za-z_-])"
)
# A hash of digits alone, where the text says it is a commit ("commit 1929380", "commits 1929380 and ...").
COMMIT_WORD = re.compile(r"\bcommits?\s+`?([0-9a-f]{7,40})\b", re.IGNORECASE)
# A tag or branch as links and checkouts name it: .../tree/NAME, .../commit/NAME, "git checkout NAME", "tag `NAME`".
REF = re.compile(r"(?:/tree/|/commit/|git checkout |git tag |tag `)([A-Za-z0-9][A-Za-z0-9._/-]*)")
ISSUE = re.compile(r"\bissues?\s*#?\s*\d+", re.IGNORECASE)


def documents() -> list[Path]:
    found = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").rglob("*.md"))]
    return [path for path in found if path.exists()]


def _in_git_checkout() -> bool:
    if shutil.which("git") is None:
        return False
    done = subprocess.run(["git", "rev-parse", "--git-dir"], cwd=ROOT, capture_output=True, check=False)
    return done.returncode == 0


def _full_history() -> bool:
    """A checkout with the whole history (a shallow clone lacks the old commits the docs name)."""
    if not _in_git_checkout():
        return False
    done = subprocess.run(
        ["git", "rev-parse", "--is-shallow-repository"], cwd=ROOT, capture_output=True, text=True, check=False
    )
    return done.returncode == 0 and done.stdout.strip() == "false"


def _resolves(ref: str) -> bool:
    done = subprocess.run(["git", "cat-file", "-e", f"{ref}^{{commit}}"], cwd=ROOT, capture_output=True, check=False)
    return done.returncode == 0


def named_refs() -> list[tuple[str, str]]:
    refs = set()
    for path in documents():
        text = path.read_text()
        name = str(path.relative_to(ROOT))
        refs |= {(name, h) for h in HASH.findall(text) + COMMIT_WORD.findall(text)}
        refs |= {(name, r.rstrip(".")) for r in REF.findall(text) if r.rstrip(".") not in {"COMMIT", "HASH"}}
    return sorted(refs)


def test_the_pattern_finds_hashes_and_only_hashes() -> None:
    assert HASH.findall("commit a0b2278, 6635cb1cb91c49104eac9c582a3524469cc820f4") == [
        "a0b2278", "6635cb1cb91c49104eac9c582a3524469cc820f4"]
    assert HASH.findall("1000000 steps, 2.24e-03 N/kg, 0.0091 rad, effaced, step_0001015808, 1e999999999") == []
    assert COMMIT_WORD.findall("at commit 1929380; Commit `a0b2278`") == ["1929380", "a0b2278"]
    assert REF.findall("[x](../../tree/round1-experiments) and `git checkout 1929380`") == [
        "round1-experiments", "1929380"]


def test_the_documents_name_commits() -> None:
    assert {ref for _, ref in named_refs()} >= {"a0b2278", "1929380"}


@pytest.mark.skipif(not _full_history(), reason="not in a git checkout with the whole history")
@pytest.mark.parametrize(("document", "ref"), named_refs())
def test_named_commit_or_tag_exists(document: str, ref: str) -> None:
    assert _resolves(ref), f"{document} names {ref!r}, which is no commit or tag of this repository"


@pytest.mark.parametrize("path", documents(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_issue_numbers(path: Path) -> None:
    found = ISSUE.findall(path.read_text())
    assert not found, f"{path.relative_to(ROOT)} names {found}: say what the change is, not its issue"
