#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Every source file of the repository names its licence in its first lines (CTest: repo.spdx).

usage: check-spdx.py SOURCE [--fix]

A source file is C++, Python, shell, CMake (CMakeLists.txt, *.cmake), a configured template
(*.in), the live view's JavaScript, CSS and HTML, the linker script or pyproject.toml. Its first
line, or the line after a shebang (or after <!DOCTYPE html>), must be the comment
`SPDX-License-Identifier: Apache-2.0` in the file's comment syntax. Data, Markdown, JSON and the
third-party test vectors are not source files (NOTICE names those). Files are git's tracked and
untracked-but-not-ignored ones, or, outside a git work tree, every file below SOURCE but hidden
folders and build*/. --fix writes the line where it is missing and prints each file it changed.
"""
import pathlib
import subprocess
import sys

TAG = "SPDX-License-Identifier: Apache-2.0"
LINE = {"//": f"// {TAG}\n", "#": f"# {TAG}\n", "/*": f"/* {TAG} */\n",
        "<!--": f"<!-- {TAG} -->\n"}
BY_SUFFIX = {".cpp": "//", ".hpp": "//", ".h": "//", ".c": "//", ".js": "//", ".py": "#",
             ".pyi": "#", ".sh": "#", ".cmake": "#", ".toml": "#", ".css": "/*", ".ld": "/*",
             ".html": "<!--"}


def comment_style(path):
    """The comment syntax of a source file, or None when it is not one."""
    name = path.name
    if name == "CMakeLists.txt":
        return "#"
    if name.endswith(".in"):  # a template: the syntax of what it becomes
        inner = pathlib.Path(name[:-3])
        return "#" if inner.suffix == ".pc" else BY_SUFFIX.get(inner.suffix)
    return BY_SUFFIX.get(path.suffix)


def repository_files(source):
    try:
        out = subprocess.run(["git", "-C", str(source), "ls-files", "-z", "--cached", "--others",
                              "--exclude-standard"], check=True, capture_output=True).stdout
        names = [n for n in out.decode().split("\0") if n]
    except (OSError, subprocess.CalledProcessError):
        names = [str(p.relative_to(source)) for p in source.rglob("*")
                 if not any(part.startswith((".", "build")) for part in
                            p.relative_to(source).parts)]
    return sorted(n for n in names if not n.startswith(".") and "/." not in n)


def header_at(lines):
    """Index of the line that must hold the tag: after a shebang or a doctype."""
    return 1 if lines and (lines[0].startswith("#!") or
                           lines[0].lower().startswith("<!doctype")) else 0


def main():
    source = pathlib.Path(sys.argv[1]).resolve()
    fix = "--fix" in sys.argv[2:]
    missing = []
    checked = 0
    for name in repository_files(source):
        path = source / name
        style = comment_style(path)
        if style is None or path.is_symlink() or not path.is_file():
            continue
        checked += 1
        lines = path.read_text().splitlines(keepends=True)
        at = header_at(lines)
        if at < len(lines) and TAG in lines[at]:
            continue
        if fix:
            lines.insert(at, LINE[style])
            path.write_text("".join(lines))
            print(f"added: {name}")
        else:
            missing.append(name)
    if missing:
        print(f"{len(missing)} of {checked} source files lack '{TAG}' on their first line "
              f"(after a shebang); scripts/check-spdx.py SOURCE --fix adds it:")
        for name in missing:
            print(f"  {name}")
        return 1
    print(f"check-spdx: {checked} source files, each with '{TAG}'")
    return 0


if __name__ == "__main__":
    sys.exit(main())
