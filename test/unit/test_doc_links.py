"""Every relative link and image in README.md and docs/*.md points at a file that exists (and,
with a #fragment into a Markdown file, at one of its headings)."""
import glob
import os
import re

import pytest

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
DOCUMENTS = sorted([os.path.join(ROOT, "README.md")] + glob.glob(os.path.join(ROOT, "docs", "*.md")))
LINK = re.compile(r"!?\[(?:[^\]\\]|\\.)*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
EXTERNAL = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")      # http:, https:, mailto:, ...


def _prose(text):
    """The text without fenced code blocks and inline code spans, where brackets are no links."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    return re.sub(r"`[^`\n]*`", "", text)


def links(path):
    with open(path, encoding="utf-8") as handle:
        return LINK.findall(_prose(handle.read()))


def anchors(path):
    """The fragments GitHub gives the headings of a Markdown file."""
    with open(path, encoding="utf-8") as handle:
        return anchors_in(handle.read())


def anchors_in(text):
    """The fragments of the headings of ``text``: lower case, punctuation dropped, spaces as
    hyphens, a repeated heading numbered (-1, -2, ...)."""
    seen, result = {}, set()
    for line in re.sub(r"^```.*?^```", "", text, flags=re.S | re.M).splitlines():
        match = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not match:
            continue
        slug = re.sub(r"[^\w\- ]", "", match.group(1).strip().lower()).replace(" ", "-")
        count = seen.get(slug, 0)
        seen[slug] = count + 1
        result.add(slug if count == 0 else f"{slug}-{count}")
    return result


def test_the_anchors_are_githubs():
    assert anchors_in("# The rendered camera (bench/render)\n## Quick start: simulation\n"
                      "## `marker_detector`, ours\n## A\n## A\n") == {
        "the-rendered-camera-benchrender", "quick-start-simulation", "marker_detector-ours", "a", "a-1"}


def test_there_are_documents_with_links():
    assert len(DOCUMENTS) >= 10 and sum(len(links(path)) for path in DOCUMENTS) >= 50


@pytest.mark.parametrize("path", DOCUMENTS, ids=lambda p: os.path.relpath(p, ROOT))
def test_every_relative_link_resolves(path):
    broken = []
    for target in links(path):
        if EXTERNAL.match(target):
            continue
        file_part, _, fragment = target.partition("#")
        resolved = os.path.normpath(os.path.join(os.path.dirname(path), file_part)) if file_part else path
        if not os.path.exists(resolved):
            broken.append(f"{target}: no file {os.path.relpath(resolved, ROOT)}")
        elif fragment and resolved.endswith(".md") and fragment not in anchors(resolved):
            broken.append(f"{target}: no heading #{fragment} in {os.path.relpath(resolved, ROOT)}")
    assert not broken, f"{os.path.relpath(path, ROOT)}: broken links: {broken}"
