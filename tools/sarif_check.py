#!/usr/bin/env python3
"""Reads `wmm check --format sarif` with Microsoft's SARIF tools (`pip install sarif-tools`)
and checks that they find what `wmm check --format json` reports, diagnostic for diagnostic:
the tool, the rule (the diagnostic's code), the level, the file and the line.

    python3 tools/sarif_check.py WMM MISSION.wmm...

WMM is the wmm binary. Exits 1 on the first mismatch, with what differs. CI runs it on every
mission of tests/bad/ and on the shipped missions.
"""

import json
import subprocess
import sys
import tempfile

from sarif import loader


def check(wmm, mission, tmp):
    as_json = subprocess.run([wmm, "check", mission, "--format", "json"], capture_output=True)
    as_sarif = subprocess.run([wmm, "check", mission, "--format", "sarif"], capture_output=True)
    if as_json.returncode != as_sarif.returncode or as_json.returncode not in (0, 1):
        return f"exit {as_json.returncode} for json, {as_sarif.returncode} for sarif"
    doc = json.loads(as_json.stdout)
    path = f"{tmp}/out.sarif"
    with open(path, "wb") as f:
        f.write(as_sarif.stdout)
    records = loader.load_sarif_file(path).get_records()
    want = [
        {
            "Tool": "wmm",
            "Code": d["code"],
            "Severity": d["severity"],
            "Location": d["file"],
            "Line": d["range"]["start"]["line"] if d["range"] else 1,
        }
        for d in doc["diagnostics"]
    ]
    got = [{k: r[k] for k in ("Tool", "Code", "Severity", "Location", "Line")} for r in records]
    if got != want:
        return f"SARIF tools read {got}, the JSON report has {want}"
    if (as_json.returncode == 0) != doc["ok"]:
        return f"exit {as_json.returncode} but ok is {doc['ok']}"
    return len(want)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    wmm, missions = sys.argv[1], sys.argv[2:]
    total = 0
    with tempfile.TemporaryDirectory() as tmp:
        for m in missions:
            n = check(wmm, m, tmp)
            if isinstance(n, str):
                sys.exit(f"{m}: {n}")
            total += n
    print(f"ok: SARIF tools read the {total} diagnostics of {len(missions)} missions as the JSON report has them")


if __name__ == "__main__":
    main()
