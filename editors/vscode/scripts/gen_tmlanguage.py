#!/usr/bin/env python3
"""Writes syntaxes/wmm.tmLanguage.json, the TextMate grammar of the wmm mission language, with
the keywords of lang/src/keywords.rs (the table wmm's own parser, checks and formatter share),
so that the editors' highlighting cannot drift from the language.

    python3 editors/vscode/scripts/gen_tmlanguage.py          # writes the grammar
    python3 editors/vscode/scripts/gen_tmlanguage.py --check  # exits 1 if it is not up to date
"""

import json
import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..", "..")
OUT = os.path.join(HERE, "..", "syntaxes", "wmm.tmLanguage.json")

# Guard words have scopes of their own: `done` and `contact` are constants of a guard (`contact`
# also starts `contact at F`), `and`/`or`/`not` operators, `success`/`failure` outcomes.
GUARD = ["done", "contact"]
LOGICAL = ["and", "or", "not"]
OUTCOMES = ["success", "failure"]


def keywords():
    src = open(os.path.join(ROOT, "lang", "src", "keywords.rs"), encoding="utf-8").read()
    table = src[src.index("pub const KEYWORDS"):]
    table = table[: table.index("];")]
    words = re.findall(r'\("([a-z_]+)", Kind::', table)
    if len(words) < 50:
        sys.exit(f"only {len(words)} keywords read from lang/src/keywords.rs")
    return words


def grammar():
    words = keywords()
    plain = [w for w in words if w not in GUARD + LOGICAL + OUTCOMES]
    kw = "|".join(plain)
    every = "|".join(words)
    ident = r"[A-Za-z_][A-Za-z0-9_]*"
    cap = lambda *names: {str(k + 1): {"name": n} for k, n in enumerate(names)}
    return {
        "$schema": "https://raw.githubusercontent.com/martinring/tmlanguage/master/tmlanguage.json",
        "name": "wmm",
        "scopeName": "source.wmm",
        "fileTypes": ["wmm"],
        "comment": "The wmm mission language (docs/language.md). Written by "
        "editors/vscode/scripts/gen_tmlanguage.py from lang/src/keywords.rs; checked by "
        "editors/vscode/test/grammar.test.js against the tree-sitter grammar's highlight "
        "assertions.",
        "patterns": [{"include": f"#{p}"} for p in
                     ["comment", "definitions", "string", "quantity", "guard", "keyword", "punctuation"]],
        "repository": {
            "comment": {"name": "comment.line.double-slash.wmm", "match": "//.*$"},
            "string": {"name": "string.quoted.double.wmm", "match": '"[^"\\n]*"'},
            "definitions": {"patterns": [
                {"match": r'\b(mission)\s+("[^"\n]*")',
                 "captures": cap("keyword.other.mission.wmm", "string.quoted.double.mission-name.wmm")},
                {"match": rf"\b(task)\s+({ident})",
                 "captures": cap("keyword.other.task.wmm", "entity.name.function.state.wmm")},
                {"match": rf"\b(final)\s+({ident})(?:\s+(success|failure)\b)?",
                 "captures": cap("keyword.other.final.wmm", "entity.name.function.state.wmm",
                                 "constant.language.outcome.wmm")},
                {"match": rf"\b(constraint)\s+({ident})\s*(=)\s*({ident})",
                 "captures": cap("keyword.other.constraint.wmm", "variable.other.constraint.wmm",
                                 "keyword.operator.assignment.wmm", "support.function.potential.wmm")},
                {"match": rf"\b(param)\s+({ident})",
                 "captures": cap("keyword.other.param.wmm", "variable.other.constant.param.wmm")},
                {"match": rf"\b(use|ignore)\s+({ident})",
                 "captures": cap("keyword.other.wmm", "variable.other.constraint.wmm")},
                {"match": rf"\b(control|operational|weight)\s+({ident})",
                 "captures": cap("keyword.other.wmm", "constant.language.choice.wmm")},
                {"match": rf"(->)\s*({ident})",
                 "captures": cap("keyword.operator.arrow.wmm", "entity.name.function.state.wmm")},
                {"match": r"\b(contact)\s+(at)\b", "captures": cap("keyword.other.wmm", "keyword.other.wmm")},
            ]},
            # A number and its unit, on the same line; a keyword after a number is no unit
            # (`0.01 for 2 s`), as in wmm's parser.
            "quantity": {
                "match": rf"(?<![A-Za-z0-9_])([+-]?[0-9]+(?:\.[0-9]+)?(?:[eE][+-]?[0-9]+)?)"
                         rf"(?:[ \t]*(?!(?:{every})(?![A-Za-z0-9_/^²·*]))([A-Za-z][A-Za-z0-9/^²·*]*))?",
                "captures": cap("constant.numeric.wmm", "entity.name.type.unit.wmm"),
            },
            "guard": {"patterns": [
                {"match": rf"\b(?!(?:{every})\b)({ident})\s*(<=|>=|<|>)",
                 "captures": cap("variable.language.sensor.wmm", "keyword.operator.comparison.wmm")},
                {"match": rf"\b({'|'.join(GUARD)})\b", "name": "constant.language.guard.wmm"},
                {"match": rf"\b({'|'.join(LOGICAL)})\b", "name": "keyword.operator.logical.wmm"},
                {"match": r"<=|>=|<|>", "name": "keyword.operator.comparison.wmm"},
            ]},
            "keyword": {"patterns": [
                {"match": rf"\b({kw})\b", "name": "keyword.other.wmm"},
                {"match": "=", "name": "keyword.operator.assignment.wmm"},
            ]},
            "punctuation": {"patterns": [
                {"match": r"[{}()]", "name": "punctuation.bracket.wmm"},
                {"match": ",", "name": "punctuation.separator.wmm"},
            ]},
        },
    }


def main():
    text = json.dumps(grammar(), indent=2, ensure_ascii=False) + "\n"
    if "--check" in sys.argv:
        current = open(OUT, encoding="utf-8").read() if os.path.exists(OUT) else ""
        if current != text:
            print(f"{OUT} is not what {__file__} writes: run it")
            return 1
        return 0
    with open(OUT, "w", encoding="utf-8") as f:
        f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
