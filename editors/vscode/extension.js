// Starts `bgl lsp` for .bgl files: the whole extension is this client.
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const config = vscode.workspace.getConfiguration("bgl");
  const args = ["lsp"];
  for (const dir of config.get("lib", [])) args.push("--lib", dir);
  const server = { command: config.get("path", "bgl"), args };
  client = new LanguageClient("bgl", "bgl", server, {
    documentSelector: [{ scheme: "file", language: "bgl" }],
  });
  client.start();
  context.subscriptions.push({ dispose: () => client && client.stop() });
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
