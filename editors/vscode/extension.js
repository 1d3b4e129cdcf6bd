// The wmm extension: `*.wmm` files are highlighted by syntaxes/wmm.tmLanguage.json and served
// by `wmm lsp` (the `wmm.path` setting names the executable).
'use strict';

const vscode = require('vscode');
const { LanguageClient } = require('vscode-languageclient/node');

let client;

function activate(context) {
  const config = vscode.workspace.getConfiguration('wmm');
  const command = config.get('path') || 'wmm';
  const serverOptions = { command, args: ['lsp'] };
  const clientOptions = {
    documentSelector: [
      { scheme: 'file', language: 'wmm' },
      { scheme: 'untitled', language: 'wmm' },
    ],
    initializationOptions: { debounce_ms: config.get('debounceMs') },
  };
  client = new LanguageClient('wmm', 'wmm lsp', serverOptions, clientOptions);
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
