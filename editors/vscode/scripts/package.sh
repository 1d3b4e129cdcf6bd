#!/usr/bin/env bash
# Builds editors/vscode/wmm.vsix: the grammar checked fresh and tested with VS Code's own
# tokenizer, then packaged by vsce with the language client it needs. Given a wmm binary
# (`bash editors/vscode/scripts/package.sh target/release/wmm`), also drives its `wmm lsp` with
# the protocol libraries the client is built on.
set -euo pipefail
wmm=${1:+$(realpath "$1")}
cd "$(dirname "$0")/.."
python3 scripts/gen_tmlanguage.py --check
npm ci --no-audit --no-fund
node test/grammar.test.js
if [ -n "$wmm" ]; then node test/server.test.js "$wmm"; fi
npx vsce package --out wmm.vsix
# The package holds the manifest, the grammar, the client and its dependency.
python3 - <<'PY'
import zipfile
names = zipfile.ZipFile("wmm.vsix").namelist()
for want in ["extension/package.json", "extension/extension.js", "extension/syntaxes/wmm.tmLanguage.json",
             "extension/language-configuration.json", "extension/node_modules/vscode-languageclient/node.js"]:
    assert want in names, f"{want} is not in wmm.vsix"
PY
echo "wrote $(pwd)/wmm.vsix"
