// Starts `tcasm lsp` for T-code files.
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const config = vscode.workspace.getConfiguration("tcode");
  const command = config.get("server.path", "tcasm");
  const include = config.get("server.include", []);
  client = new LanguageClient(
    "tcode",
    "T-code",
    { command, args: ["lsp"] },
    {
      documentSelector: [{ language: "tcode" }],
      initializationOptions: { include },
    },
  );
  context.subscriptions.push(client);
  client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
