// `wmm lsp` driven by the JSON-RPC and protocol libraries the extension's language client is
// built on (vscode-jsonrpc, vscode-languageserver-protocol, installed with
// vscode-languageclient): the initialize handshake with the client's own capabilities
// (VS Code's code that builds them needs VS Code itself), a mission opened with a mistake, its
// diagnostic, hover, completion and the quick fix, each as the protocol library types them.
//
//     node editors/vscode/test/server.test.js WMM
'use strict';

const path = require('path');
const fs = require('fs');
const os = require('os');
const cp = require('child_process');
const rpc = require('vscode-jsonrpc/node');
const proto = require('vscode-languageserver-protocol');

const ROOT = path.join(__dirname, '..', '..', '..');

async function main() {
  const wmm = path.resolve(process.argv[2] || 'wmm');
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'wmm-vscode-'));
  const mission = path.join(dir, 'bad.wmm');
  const text = fs
    .readFileSync(path.join(ROOT, 'missions', 'hello.wmm'), 'utf8')
    .replace('on done -> back', 'on done -> bak')
    .replace('"../examples/', `"${path.join(ROOT, 'examples')}/`);
  fs.writeFileSync(mission, text);
  const uri = 'file://' + mission;

  const server = cp.spawn(wmm, ['lsp'], { stdio: ['pipe', 'pipe', 'inherit'] });
  const conn = rpc.createMessageConnection(
    new rpc.StreamMessageReader(server.stdout),
    new rpc.StreamMessageWriter(server.stdin),
  );
  const diagnostics = new Promise((resolve) => {
    conn.onNotification(proto.PublishDiagnosticsNotification.type, (p) => {
      if (p.uri === uri) resolve(p.diagnostics);
    });
  });
  conn.listen();
  const init = await conn.sendRequest(proto.InitializeRequest.type, {
    processId: process.pid,
    rootUri: null,
    capabilities: {
      general: { positionEncodings: [proto.PositionEncodingKind.UTF16] },
      textDocument: {
        synchronization: { didSave: true },
        hover: { contentFormat: [proto.MarkupKind.Markdown] },
        completion: { completionItem: {} },
        codeAction: { codeActionLiteralSupport: { codeActionKind: { valueSet: ['quickfix'] } } },
        rename: { prepareSupport: true },
      },
    },
    initializationOptions: { debounce_ms: 20 },
  });
  const caps = init.capabilities;
  const must = (cond, what) => {
    if (!cond) throw new Error(what);
  };
  must(caps.textDocumentSync.change === proto.TextDocumentSyncKind.Incremental, 'incremental sync');
  must(caps.hoverProvider && caps.renameProvider.prepareProvider, 'hover, rename');
  await conn.sendNotification(proto.InitializedNotification.type, {});
  await conn.sendNotification(proto.DidOpenTextDocumentNotification.type, {
    textDocument: { uri, languageId: 'wmm', version: 1, text },
  });
  const d = (await diagnostics).find((d) => d.code === 'wmm::check::unknown_task');
  must(d && d.severity === proto.DiagnosticSeverity.Error, 'the unknown target is an error');
  must(proto.Diagnostic.is(d), 'a protocol Diagnostic');
  const line = text.split('\n')[d.range.start.line];
  must(line.slice(d.range.start.character, d.range.end.character) === 'bak', `range ${JSON.stringify(d.range)}`);

  const trapezoid = { line: d.range.start.line - 1, character: text.split('\n')[d.range.start.line - 1].indexOf('trapezoid') + 2 };
  const hover = await conn.sendRequest(proto.HoverRequest.type, { textDocument: { uri }, position: trapezoid });
  must(proto.MarkupContent.is(hover.contents) && hover.contents.value.includes('"trapezoid"'), 'hover');

  const items = await conn.sendRequest(proto.CompletionRequest.type, {
    textDocument: { uri },
    position: d.range.start,
  });
  const labels = items.map((i) => i.label);
  must(labels.includes('back') && labels.includes('finish'), `completion: ${labels}`);

  const actions = await conn.sendRequest(proto.CodeActionRequest.type, {
    textDocument: { uri },
    range: d.range,
    context: { diagnostics: [d] },
  });
  must(actions.length === 1 && proto.CodeAction.is(actions[0]), 'one code action');
  must(actions[0].kind === proto.CodeActionKind.QuickFix, 'a quick fix');
  const edit = actions[0].edit.changes[uri][0];
  must(proto.TextEdit.is(edit) && edit.newText === 'back', `the edit ${JSON.stringify(edit)}`);

  await conn.sendRequest(proto.ShutdownRequest.type);
  await conn.sendNotification(proto.ExitNotification.type);
  const code = await new Promise((resolve) => server.on('exit', resolve));
  must(code === 0, `wmm lsp exited ${code}`);
  conn.dispose();
  fs.rmSync(dir, { recursive: true });
  console.log(`wmm lsp answered vscode-languageserver-protocol ${require('vscode-languageserver-protocol/package.json').version}: diagnostic, hover, ${labels.length} completions, quick fix \`${actions[0].title}\``);
}

main().catch((e) => {
  console.error('server.test.js:', e.message || e);
  process.exit(1);
});
