#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Every relative link of the repository's Markdown files leads somewhere (CTest: repo.links).

usage: check-links.py SOURCE

For each Markdown file (git's tracked and untracked-but-not-ignored ones, or, outside a git work
tree, every *.md below SOURCE but hidden folders and build*/), each inline link or image
`[text](target)` outside code blocks and code spans whose target has no scheme (http:, mailto:)
must name a file or folder that exists, relative to the Markdown file; a `#fragment` must be a
heading of the target file (GitHub's anchors: lower case, punctuation but - and _ dropped, spaces
as -). Prints every dead link with its file and line, and fails when there is one.
"""
import pathlib
import re
import subprocess
import sys

LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def markdown_files(source):
    try:
        out = subprocess.run(["git", "-C", str(source), "ls-files", "-z", "--cached", "--others",
                              "--exclude-standard", "--", "*.md"],
                             check=True, capture_output=True).stdout
        names = [n for n in out.decode().split("\0") if n]
    except (OSError, subprocess.CalledProcessError):
        names = [str(p.relative_to(source)) for p in source.rglob("*.md")
                 if not any(part.startswith((".", "build")) for part in
                            p.relative_to(source).parts)]
    return sorted(n for n in names if (source / n).is_file())


def outside_fences(text):
    """(line number, line) of the lines outside fenced code blocks."""
    fence = None
    for number, line in enumerate(text.splitlines(), 1):
        stripped = line.lstrip()
        if fence is None and stripped.startswith(("```", "~~~")):
            fence = stripped[:3]
            continue
        if fence is not None:
            if stripped.startswith(fence):
                fence = None
            continue
        yield number, line


def prose_lines(text):
    """(line number, line) outside fenced code blocks, with code spans blanked."""
    for number, line in outside_fences(text):
        yield number, re.sub(r"(`+).*?\1", lambda m: " " * len(m.group(0)), line)


def heading_slug(text):
    text = text.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def main():
    source = pathlib.Path(sys.argv[1]).resolve()
    dead = []
    links = 0
    files = markdown_files(source)
    for name in files:
        path = source / name
        text = path.read_text()
        raw_lines = text.splitlines()
        for number, line in prose_lines(text):
            for m in LINK.finditer(line):
                target = raw_lines[number - 1][m.start(1):m.end(1)]
                if SCHEME.match(target):
                    continue
                links += 1
                file_part, _, fragment = target.partition("#")
                where = (path.parent / file_part).resolve() if file_part else path
                if not where.exists():
                    dead.append(f"{name}:{number}: {target} (no such file)")
                elif fragment and where.suffix == ".md" and where.is_file():
                    if fragment not in anchors_of(where):
                        dead.append(f"{name}:{number}: {target} (no heading #{fragment})")
    if dead:
        print(f"{len(dead)} dead relative links in the Markdown files:")
        for d in dead:
            print(f"  {d}")
        return 1
    print(f"check-links: {links} relative links in {len(files)} Markdown files, none dead")
    return 0


def anchors_of(path):
    """The anchors of a Markdown file, from its raw headings (code spans kept)."""
    seen = {}
    found = set()
    for _, line in outside_fences(path.read_text()):
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            slug = heading_slug(m.group(1))
            n = seen.get(slug, 0)
            seen[slug] = n + 1
            found.add(slug if n == 0 else f"{slug}-{n}")
    return found


if __name__ == "__main__":
    sys.exit(main())
