#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The man pages and the bash completion of `takens`, made from the program's own --help.

Run at build time (tools/CMakeLists.txt) after the program is linked:

    cli_docs.py TAKENS VERSION OUT [--help2man PATH]

writes OUT/man/takens.1 and OUT/man/takens-SUBCOMMAND.1 (help2man, one page per subcommand
that `takens --help` lists) and OUT/completion/takens (bash). Both come from what the program
prints, so a new subcommand or option is in them at the next build. `--check` instead reads the
installed files back and fails when a subcommand or option is missing (the install test).
"""

import argparse
import os
import re
import stat
import subprocess
import sys
import tempfile

# An option's line in CLI11's help: two spaces, its names ("-o,--output"), then either one space
# and its value's type ("TEXT:{csv,json}=csv", "INT:expected frames, 1 to 500=20") or the column
# gap before the description (a flag).
OPTION_LINE = re.compile(r"^  (-[A-Za-z0-9?](?:,--[A-Za-z0-9][A-Za-z0-9-]*)*|--[A-Za-z0-9][A-Za-z0-9-]*)"
                         r"(\{[^}]*\})?( [A-Z][A-Z_]*(?:[:= ].*)?)?(?:  |$)")


def run_help(takens, args):
    out = subprocess.run([takens, *args, "--help"], check=True, capture_output=True, text=True,
                         env={**os.environ, "COLUMNS": "200"})
    return out.stdout


def subcommands(top_help):
    """(name, summary) of each subcommand in the Subcommands: section of `takens --help`."""
    found, inside = [], False
    for line in top_help.splitlines():
        if re.match(r"^[A-Za-z].*:$", line):
            inside = line.lower().startswith("subcommands")
            continue
        m = re.match(r"^  ([a-z][a-z0-9-]*)\s+(.*)$", line) if inside else None
        if m:
            found.append((m.group(1), m.group(2).strip()))
    if not found:
        sys.exit("cli_docs: no subcommands in `takens --help`")
    return found


def options(help_text):
    """{name: False (a flag), "number", "text" (a value) or its list of choices}."""
    opts = {}
    section = ""
    for line in help_text.splitlines():
        if re.match(r"^[A-Za-z].*:$", line):
            section = line.lower()
            continue
        if not section.startswith("options"):
            continue
        m = OPTION_LINE.match(line)
        if not m:
            continue
        names = m.group(1).split(",")
        kind = m.group(3)
        value = False
        if kind:
            choices = re.match(r" [A-Z][A-Z_]*:\{([^}]*)\}", kind)
            numeric = re.match(r" (INT|UINT|FLOAT|NUMBER)\b", kind)
            value = choices.group(1).split(",") if choices else "number" if numeric else "text"
        for n in names:
            opts[n] = value
    return opts


def completion(takens, subs):
    """The bash completion script, as text."""
    names = " ".join(s for s, _ in subs)
    lines = [
        "# SPDX-License-Identifier: Apache-2.0",
        "# bash completion for takens, generated from `takens ... --help` by tools/cli_docs.py.",
        "# The subcommands, then each one's options, and the values of those that list them.",
        "_takens() {",
        "  local cur=${COMP_WORDS[COMP_CWORD]} prev=${COMP_WORDS[COMP_CWORD - 1]}",
        "  local sub='' i",
        "  for ((i = 1; i < COMP_CWORD; i++)); do",
        "    case ${COMP_WORDS[i]} in",
        "    -*) ;;",
        "    *)",
        "      sub=${COMP_WORDS[i]}",
        "      break",
        "      ;;",
        "    esac",
        "  done",
        "  local opts=''",
        "  case $sub in",
        "  '')",
        f"    COMPREPLY=($(compgen -W '{names} --help --version' -- \"$cur\"))",
        "    return",
        "    ;;",
    ]
    for sub, _ in subs:
        opts = options(run_help(takens, [sub]))
        lines.append(f"  {sub})")
        lines.append(f"    opts='{' '.join(sorted(opts))}'")
        chosen = {n: v for n, v in opts.items() if isinstance(v, list)}
        numbers = sorted(n for n, v in opts.items() if v == "number")
        if chosen or numbers:
            lines.append("    case $prev in")
            for n in sorted(chosen):
                lines.append(f"    {n})")
                lines.append(f"      COMPREPLY=($(compgen -W '{' '.join(chosen[n])}' -- \"$cur\"))")
                lines.append("      return")
                lines.append("      ;;")
            if numbers:  # a number: nothing to propose, not even file names
                lines.append(f"    {'|'.join(numbers)})")
                lines.append("      compopt +o default 2>/dev/null")
                lines.append("      COMPREPLY=()")
                lines.append("      return")
                lines.append("      ;;")
            lines.append("    esac")
        lines.append("    ;;")
    lines += [
        "  *) return ;;",
        "  esac",
        "  if [[ $cur == -* ]]; then",
        "    COMPREPLY=($(compgen -W \"$opts\" -- \"$cur\"))",
        "    return",
        "  fi",
        "  # Anything else is a file, a folder or a device: the shell's own completion (-o default).",
        "  COMPREPLY=()",
        "}",
        "complete -o default -o bashdefault -F _takens takens",
        "",
    ]
    return "\n".join(lines)


def man_pages(takens, version, subs, help2man, out):
    os.makedirs(out, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        see_also = os.path.join(tmp, "see-also.h2m")
        with open(see_also, "w") as f:
            f.write("[SEE ALSO]\n" + ",\n".join(
                [r"\fBtakens\fR(1)"] + [rf"\fBtakens\-{s}\fR(1)" for s, _ in subs]) + "\n")
        pages = [("takens", [], "short-term anticipation of human body motion by DMD with delays")]
        pages += [(f"takens-{s}", [s], summary) for s, summary in subs]
        for name, args, summary in pages:
            # help2man runs PROGRAM --help and names the page after PROGRAM: a subcommand's page
            # is made from a wrapper that runs `takens SUBCOMMAND`.
            wrapper = os.path.join(tmp, name)
            with open(wrapper, "w") as f:
                f.write("#!/bin/sh\nexec " + " ".join(
                    "'" + a.replace("'", "'\\''") + "'" for a in [takens, *args]) + ' "$@"\n')
            os.chmod(wrapper, os.stat(wrapper).st_mode | stat.S_IXUSR)
            if len(summary) > 1 and summary[1].islower():  # "Record live ..." but not "MPJPE ..."
                summary = summary[0].lower() + summary[1:]
            subprocess.run([help2man, "--no-info", "--section=1", f"--version-string={version}",
                            f"--name={summary}", f"--include={see_also}",
                            f"--output={os.path.join(out, name + '.1')}", wrapper],
                           check=True, env={**os.environ, "COLUMNS": "200"})


def check(takens, prefix):
    """The installed man pages and completion cover every subcommand and option."""
    top = run_help(takens, [])
    subs = subcommands(top)
    problems = []
    man = os.path.join(prefix, "share", "man", "man1")
    comp_path = os.path.join(prefix, "share", "bash-completion", "completions", "takens")
    comp = open(comp_path).read() if os.path.exists(comp_path) else ""
    if not comp:
        problems.append(f"{comp_path}: missing or empty")
    for name, args in [("takens", [])] + [(f"takens-{s}", [s]) for s, _ in subs]:
        page_path = os.path.join(man, name + ".1")
        if not os.path.exists(page_path):
            problems.append(f"{page_path}: missing")
            continue
        page = open(page_path).read()
        for section in (".TH", ".SH NAME", ".SH SYNOPSIS", ".SH DESCRIPTION", ".SH \"SEE ALSO\""):
            if section not in page:
                problems.append(f"{page_path}: no {section}")
        # groff escapes the hyphens of option names (\-\-horizons).
        for opt in options(run_help(takens, args)):
            if opt.replace("-", r"\-") not in page:
                problems.append(f"{page_path}: {opt} not described")
            if args and not re.search(rf"(^|[ ']){re.escape(opt)}([ ')]|$)", comp, re.M):
                problems.append(f"{comp_path}: {args[0]} {opt} not completed")
        if args and not re.search(rf"^  {re.escape(args[0])}\)$", comp, re.M):
            problems.append(f"{comp_path}: subcommand {args[0]} not completed")
    for p in problems:
        print("cli_docs: " + p, file=sys.stderr)
    print(f"cli_docs: {len(subs)} subcommands checked in {prefix}, "
          f"{len(problems)} problems")
    return 1 if problems else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("takens")
    ap.add_argument("version", nargs="?")
    ap.add_argument("out")
    ap.add_argument("--help2man", default="help2man")
    ap.add_argument("--check", action="store_true",
                    help="OUT is an install prefix: check its man pages and completion")
    a = ap.parse_args()
    if a.check:
        return check(a.takens, a.out)
    subs = subcommands(run_help(a.takens, []))
    man_pages(a.takens, a.version, subs, a.help2man, os.path.join(a.out, "man"))
    os.makedirs(os.path.join(a.out, "completion"), exist_ok=True)
    with open(os.path.join(a.out, "completion", "takens"), "w") as f:
        f.write(completion(a.takens, subs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
