#!/usr/bin/env python3
"""Parses missions with the tree-sitter grammar (editors/tree-sitter-wmm, by the tree-sitter
CLI) and checks it agrees with wmm's own parser: a file parses without an ERROR or MISSING node
exactly when `wmm check --format json` reports no syntax diagnostic (`wmm::parse::*`).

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
import subprocess
import sys

GRAMMAR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "editors", "tree-sitter-wmm")


# The messages of the parser's own limits (see above).
LIMITS = ("a guard nested at most", "a finite number")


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
        if clean[m] == bool(syntax):
            wrong += 1
            if syntax:
                print(f"{m}: wmm finds {', '.join(sorted(set(syntax)))}; the grammar parses it without error")
            else:
                print(f"{m}: wmm parses it; the grammar has an ERROR or MISSING node")
    print(f"{len(missions)} missions ({valid} without a syntax error), {wrong} disagreements")
    return 1 if wrong else 0


if __name__ == "__main__":
    sys.exit(main())
