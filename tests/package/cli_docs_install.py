#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""CTest package.cli_docs: `cmake --install` into a fresh prefix puts a man page for `takens` and
for each subcommand `takens --help` lists in share/man/man1, and the bash completion in
share/bash-completion/completions; each covers every subcommand and option the program's --help
shows (tools/cli_docs.py --check), the pages render with man, and the completion completes.

    cli_docs_install.py CMAKE BUILD TAKENS CLI_DOCS_PY WORK
"""
import os
import shutil
import subprocess
import sys


def main():
    cmake, build, takens, cli_docs, work = sys.argv[1:6]
    prefix = os.path.join(work, "prefix")
    shutil.rmtree(work, ignore_errors=True)
    subprocess.run([cmake, "--install", build, "--prefix", prefix], check=True,
                   stdout=subprocess.DEVNULL)
    failures = []
    # Every subcommand and option of --help, in the pages and the completion.
    if subprocess.run([sys.executable, cli_docs, takens, prefix, "--check"]).returncode != 0:
        failures.append("cli_docs.py --check found gaps")
    man1 = os.path.join(prefix, "share", "man", "man1")
    pages = sorted(os.listdir(man1)) if os.path.isdir(man1) else []
    if "takens.1" not in pages or len(pages) < 6:
        failures.append(f"{man1}: {pages}")
    for page in pages:
        if os.path.getsize(os.path.join(man1, page)) < 500:
            failures.append(f"{page}: under 500 bytes")
    # Rendered as a reader sees it (man-db reads the file itself with -l).
    if shutil.which("man"):
        for page in pages:
            out = subprocess.run(["man", "-l", os.path.join(man1, page)], capture_output=True,
                                 text=True, env={**os.environ, "MANWIDTH": "100", "MANPAGER": "cat",
                                                 "PAGER": "cat"})
            name = page[:-2]
            if out.returncode != 0 or "NAME" not in out.stdout or "OPTIONS" not in out.stdout \
                    or name not in out.stdout:
                failures.append(f"man -l {page}: {out.returncode} {out.stderr.strip()[:200]}")
    else:
        print("cli_docs_install: no man program, pages not rendered")
    # The completion, sourced into bash and asked as bash asks it.
    completion = os.path.join(prefix, "share", "bash-completion", "completions", "takens")
    cases = [
        (["takens", ""], "eval"),
        (["takens", "fa"], "fake-device"),
        (["takens", "eval", "--proto"], "--protocol"),
        (["takens", "eval", "--protocol", ""], "h36m-mpjpe"),
        (["takens", "replay", "--method", "ad"], "adaptive"),
        (["takens", "anticipate", "--se"], "--serve"),
    ]
    for words, expected in cases:
        script = ("source \"$1\"; shift; COMP_WORDS=(\"$@\"); COMP_CWORD=$(($# - 1)); _takens; "
                  "printf '%s\\n' \"${COMPREPLY[@]}\"")
        out = subprocess.run(["bash", "-c", script, "bash", completion, *words],
                             capture_output=True, text=True)
        got = out.stdout.split()
        if out.returncode != 0 or expected not in got:
            failures.append(f"completion of {' '.join(words)!r}: {got} {out.stderr.strip()}")
    for f in failures:
        print("cli_docs_install: " + f, file=sys.stderr)
    print(f"cli_docs_install: {len(pages)} man pages, completion {completion}, "
          f"{len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
