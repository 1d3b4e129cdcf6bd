// The TextMate grammar, tokenized by the libraries VS Code itself uses (vscode-textmate with
// the Oniguruma regular expressions of vscode-oniguruma):
// - every highlight assertion of the tree-sitter grammar's test
//   (editors/tree-sitter-wmm/test/highlight/*.wmm) holds, its capture names mapped to
//   TextMate scopes, so that both grammars colour a mission alike;
// - in every mission of missions/ and examples/, each line's first word that starts an item or
//   a statement is a keyword, each number a number, and no comment swallows code before `//`.
//
//     node editors/vscode/test/grammar.test.js
'use strict';

const fs = require('fs');
const path = require('path');
const vsctm = require('vscode-textmate');
const oniguruma = require('vscode-oniguruma');

const ROOT = path.join(__dirname, '..', '..', '..');

// tree-sitter capture → the TextMate scope prefix that must be on the token.
const SCOPES = {
  keyword: 'keyword',
  'keyword.operator': 'keyword.operator.logical',
  string: 'string.quoted',
  'string.special': 'string.quoted.double.mission-name',
  number: 'constant.numeric',
  type: 'entity.name.type.unit',
  constant: 'variable.other.constant',
  variable: 'variable.other.constraint',
  'variable.builtin': 'variable.language.sensor',
  'function.builtin': 'support.function.potential',
  function: 'entity.name.function',
  operator: 'keyword.operator',
  'constant.builtin': 'constant.language',
  comment: 'comment.line',
};

async function loadGrammar() {
  const wasm = fs.readFileSync(require.resolve('vscode-oniguruma/release/onig.wasm')).buffer;
  await oniguruma.loadWASM(wasm);
  const registry = new vsctm.Registry({
    onigLib: Promise.resolve({
      createOnigScanner: (patterns) => new oniguruma.OnigScanner(patterns),
      createOnigString: (s) => new oniguruma.OnigString(s),
    }),
    loadGrammar: async (scopeName) => {
      if (scopeName !== 'source.wmm') return null;
      const file = path.join(__dirname, '..', 'syntaxes', 'wmm.tmLanguage.json');
      return vsctm.parseRawGrammar(fs.readFileSync(file, 'utf8'), file);
    },
  });
  return registry.loadGrammar('source.wmm');
}

function tokenize(grammar, text) {
  let stack = vsctm.INITIAL;
  return text.split('\n').map((line) => {
    const r = grammar.tokenizeLine(line, stack);
    stack = r.ruleStack;
    return { line, tokens: r.tokens };
  });
}

function scopesAt(lineTokens, column) {
  const t = lineTokens.tokens.find((t) => t.startIndex <= column && column < t.endIndex);
  return t ? t.scopes : [];
}

function checkAssertions(grammar, file, failures) {
  const lines = fs.readFileSync(file, 'utf8').split('\n');
  const tokenized = tokenize(grammar, lines.join('\n'));
  let source = -1;
  let count = 0;
  lines.forEach((line, k) => {
    const m = line.match(/^(\s*)\/\/(\s*)(\^|<-)\s+(\S+)/);
    if (!m) {
      source = k;
      return;
    }
    const column = m[3] === '<-' ? m[1].length : line.indexOf('^');
    const want = SCOPES[m[4]];
    if (!want) {
      failures.push(`${file}:${k + 1}: no TextMate scope for the capture ${m[4]}`);
      return;
    }
    count += 1;
    const scopes = scopesAt(tokenized[source], column);
    if (!scopes.some((s) => s.startsWith(want))) {
      failures.push(
        `${path.relative(ROOT, file)}:${source + 1}:${column + 1} \`${lines[source].slice(column, column + 12)}\`: ` +
          `want ${want} (${m[4]}), have ${scopes.join(' ')}`,
      );
    }
  });
  return count;
}

const STARTS = new Set([
  'robot', 'scene', 'period', 'actuator', 'control', 'operational', 'weight', 'blend',
  'slow_down', 'alpha_max', 'takeover', 'constraint', 'param', 'task', 'final', 'move', 'hold',
  'push', 'teleop', 'use', 'ignore', 'on', 'gain', 'activate', 'release', 'filter_gain',
  'mission', 'contact',
]);

function checkMission(grammar, file, failures) {
  const tokenized = tokenize(grammar, fs.readFileSync(file, 'utf8'));
  let checked = 0;
  tokenized.forEach(({ line, tokens }, k) => {
    const where = `${path.relative(ROOT, file)}:${k + 1}`;
    const first = line.match(/^\s*([a-z_]+)\b/);
    if (first && STARTS.has(first[1])) {
      checked += 1;
      const scopes = scopesAt({ tokens }, line.indexOf(first[1]));
      if (!scopes.some((s) => s.startsWith('keyword'))) {
        failures.push(`${where}: \`${first[1]}\` is not a keyword: ${scopes.join(' ')}`);
      }
    }
    const code = line.replace(/"[^"\n]*"/g, (s) => ' '.repeat(s.length));
    const comment = code.indexOf('//');
    for (const n of code.matchAll(/(?<![A-Za-z0-9_.])[0-9]+(\.[0-9]+)?/g)) {
      if (comment >= 0 && n.index > comment) break;
      checked += 1;
      const scopes = scopesAt({ tokens }, n.index);
      if (!scopes.some((s) => s.startsWith('constant.numeric'))) {
        failures.push(`${where}:${n.index + 1}: \`${n[0]}\` is not a number: ${scopes.join(' ')}`);
      }
    }
    if (comment > 0) {
      const before = scopesAt({ tokens }, comment - 1);
      if (before.some((s) => s.startsWith('comment')) && code.slice(0, comment).trim() !== '') {
        failures.push(`${where}: the comment starts before \`//\``);
      }
    }
  });
  return checked;
}

async function main() {
  const grammar = await loadGrammar();
  const failures = [];
  const highlights = path.join(ROOT, 'editors', 'tree-sitter-wmm', 'test', 'highlight');
  let assertions = 0;
  for (const f of fs.readdirSync(highlights)) {
    assertions += checkAssertions(grammar, path.join(highlights, f), failures);
  }
  let checked = 0;
  let missions = 0;
  for (const dir of ['missions', 'examples/language']) {
    for (const f of fs.readdirSync(path.join(ROOT, dir)).filter((f) => f.endsWith('.wmm'))) {
      missions += 1;
      checked += checkMission(grammar, path.join(ROOT, dir, f), failures);
    }
  }
  for (const f of failures) console.error(f);
  console.log(
    `${assertions} highlight assertions, ${missions} missions (${checked} tokens checked): ` +
      `${failures.length} failures`,
  );
  if (assertions < 15 || missions < 20 || failures.length > 0) process.exit(1);
}

main().catch((e) => {
  console.error(e);
  process.exit(1);
});
