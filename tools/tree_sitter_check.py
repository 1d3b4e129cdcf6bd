#!/usr/bin/env python3
"""Parses missions with the tree-sitter grammar (editors/tree-sitter-wmm, by the tree-sitter
CLI) and checks it agrees with wmm's own parser: a file parses without an ERROR or MISSING node
exactly when `wmm check --format json` reports no syntax diagnostic (`wmm::parse::*`). On each
file that parses cleanly, the fold and indent queries must capture exactly its blocks, as an
independent brace matcher (comments and strings aside) finds them: a fold and an indent per
`{ ... }` pair, from the line of its `{` to the line of its `}`.

    python3 tools/tree_sitter_check.py TREE_SITTER WMM MISSION.wmm...

TREE_SITTER is the tree-sitter CLI, WMM the wmm binary. Prints each disagreement and exits 1
if there is one. CI runs it on missions/, examples/ and tests/bad/.

Two of wmm's syntax diagnostics are limits of its parser, not of the language's grammar, and
a grammar has no business knowing them: a guard nested deeper than 32 (a bound against stack
overflow) and a number too large for a double. A file whose only syntax diagnostics are these
is expected to parse cleanly.
"""

import json
import os
import re
import subprocess
import sys

GRAMMAR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "editors", "tree-sitter-wmm")


# The messages of the parser's own limits (see above).
LIMITS = ("a guard nested at most", "a finite number")


def blocks(text):
    """The (line of `{`, line of its `}`) of every block, 0-based, comments and strings aside."""
    out, stack, line, k = set(), [], 0, 0
    while k < len(text):
        c = text[k]
        if c == "\n":
            line += 1
        elif text.startswith("//", k):
            k = text.find("\n", k)
            k = len(text) if k < 0 else k
            continue
        elif c == '"':
            end = text.find('"', k + 1)
            k = len(text) if end < 0 else end + 1
            continue
        elif c == "{":
            stack.append(line)
        elif c == "}" and stack:
            out.add((stack.pop(), line))
        k += 1
    return out


def captures(tree_sitter, query, missions):
    """By mission, the (name, start line, end line) of every capture of `query` (one run of the
    CLI for all: `-p` rebuilds the parser each time)."""
    out = subprocess.run(
        [tree_sitter, "query", "-p", GRAMMAR, os.path.join(GRAMMAR, "queries", query), *missions],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    found = {m: [] for m in missions}
    current = None
    for line in out.splitlines():
        if line in found:
            current = line
            continue
        m = re.search(r"capture: (?:\d+ - )?([\w.]+), start: \((\d+), \d+\), end: \((\d+), \d+\)", line)
        if m and current is not None:
            found[current].append((m.group(1), int(m.group(2)), int(m.group(3))))
    return found


def check_queries(tree_sitter, missions):
    """By mission, what the fold and indent queries get wrong on it."""
    folds = captures(tree_sitter, "folds.scm", missions)
    indents = captures(tree_sitter, "indents.scm", missions)
    out = {}
    for mission in missions:
        want = blocks(open(mission, encoding="utf-8").read())
        got_folds = {(a, b) for name, a, b in folds[mission] if name == "fold"}
        begins = {(a, b) for name, a, b in indents[mission] if name == "indent.begin"}
        ends = {a for name, a, b in indents[mission] if name == "indent.end"}
        wrong = []
        if got_folds != want:
            wrong.append(f"folds {sorted(got_folds ^ want)} differ from the blocks")
        if begins != want:
            wrong.append(f"indents {sorted(begins ^ want)} differ from the blocks")
        if ends != {b for _, b in want}:
            wrong.append("an indent does not end at each block's `}`")
        out[mission] = wrong
    return out


def main():
    tree_sitter, wmm, missions = sys.argv[1], sys.argv[2], sys.argv[3:]
    out = subprocess.run(
        [tree_sitter, "parse", "-p", GRAMMAR, "--quiet", "--json-summary", *missions],
        capture_output=True,
        text=True,
    )
    summary = json.loads(out.stdout[out.stdout.index("{"):])
    clean = {s["file"]: s["successful"] for s in summary["parse_summaries"]}
    if len(clean) != len(missions):
        print(f"tree-sitter parsed {len(clean)} of {len(missions)} files")
        return 1
    wrong = 0
    valid = 0
    parsed = []
    for m in missions:
        checked = subprocess.run([wmm, "check", m, "--format", "json"], capture_output=True)
        if checked.returncode not in (0, 1):
            print(f"{m}: wmm check exited {checked.returncode}")
            wrong += 1
            continue
        syntax = [
            d["code"]
            for d in json.loads(checked.stdout)["diagnostics"]
            if d["code"].startswith("wmm::parse::") and not any(l in d["message"] for l in LIMITS)
        ]
        valid += not syntax
        if clean[m] and not syntax:
            parsed.append(m)
        if clean[m] == bool(syntax):
            wrong += 1
            if syntax:
                print(f"{m}: wmm finds {', '.join(sorted(set(syntax)))}; the grammar parses it without error")
            else:
                print(f"{m}: wmm parses it; the grammar has an ERROR or MISSING node")
    for m, whys in check_queries(tree_sitter, parsed).items():
        for why in whys:
            wrong += 1
            print(f"{m}: {why}")
    print(
        f"{len(missions)} missions ({valid} without a syntax error, their folds and indents "
        f"checked), {wrong} disagreements"
    )
    return 1 if wrong else 0


if __name__ == "__main__":
    sys.exit(main())
