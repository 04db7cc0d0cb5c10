// @ts-check
// The VS Code client of `descent lsp`. Everything the editor shows beyond highlighting
// (diagnostics, hover, definitions, completion, formatting, …) comes from the server; this file
// only starts it, restarts it, and says what to do when it cannot be started.
//
// Plain JavaScript (type-checked by `tsc --checkJs` in the tests), so that the extension runs
// as checked in: no build step between `npm ci` and `vsce package` or F5.
'use strict';

const vscode = require('vscode');
const { LanguageClient, TransportKind } = require('vscode-languageclient/node');
const { serverCommand } = require('./server');

/**
 * The running client, if any. A new one is made for every (re)start.
 * @type {LanguageClient | undefined}
 */
let client;

/**
 * The output channel, shared by every client so that logs survive a restart.
 * @type {vscode.OutputChannel | undefined}
 */
let output;

/**
 * The watcher of `.descent` files on disk (imports edited outside the editor).
 * @type {vscode.FileSystemWatcher | undefined}
 */
let watcher;

/**
 * Restarts run one after another, never interleaved (a settings change during a restart).
 * @type {Promise<void>}
 */
let queue = Promise.resolve();

/** @param {vscode.ExtensionContext} context */
async function activate(context) {
  output = vscode.window.createOutputChannel('descent');
  watcher = vscode.workspace.createFileSystemWatcher('**/*.descent');
  context.subscriptions.push(
    output,
    watcher,
    vscode.commands.registerCommand('descent.restartServer', restart),
    vscode.workspace.onDidChangeConfiguration((event) => {
      if (event.affectsConfiguration('descent.server.path')) void restart();
    }),
  );
  await enqueue(start);
}

async function deactivate() {
  await enqueue(stop);
}

/** Stops the server (if it runs) and starts it again with the current settings. */
function restart() {
  return enqueue(async () => {
    await stop();
    await start();
  });
}

/** @param {() => Promise<void>} job */
function enqueue(job) {
  queue = queue.then(job, job);
  return queue;
}

async function start() {
  const folders = (vscode.workspace.workspaceFolders ?? []).map((folder) => folder.uri.fsPath);
  const setting = vscode.workspace.getConfiguration('descent').get('server.path');
  const { command, args } = serverCommand(setting, folders);

  /** @type {import('vscode-languageclient/node').Executable} */
  const executable = { command, args, transport: TransportKind.stdio };
  /** @type {import('vscode-languageclient/node').LanguageClientOptions} */
  const clientOptions = {
    documentSelector: [
      { scheme: 'file', language: 'descent' },
      { scheme: 'untitled', language: 'descent' },
    ],
    synchronize: { fileEvents: watcher },
    outputChannel: output,
  };
  // The id `descent` makes the client read `descent.trace.server` by itself.
  const next = new LanguageClient(
    'descent',
    'descent language server',
    { run: executable, debug: executable },
    clientOptions,
  );
  client = next;
  try {
    await next.start();
  } catch (error) {
    // Not awaited: a restart queued behind this one must not wait for the user to close the
    // message.
    void reportStartFailure(`${command} ${args.join(' ')}`, error);
  }
}

/**
 * Says that the server could not start, and offers to open the setting that fixes it.
 * @param {string} commandLine
 * @param {unknown} error
 */
async function reportStartFailure(commandLine, error) {
  const reason = error instanceof Error ? error.message : String(error);
  output?.appendLine(`could not start \`${commandLine}\`: ${reason}`);
  const action = await vscode.window.showErrorMessage(
    `descent: could not start the language server \`${commandLine}\` (${reason}). ` +
      'Set `descent.server.path` to the `descent` program, then run "descent: Restart Language Server".',
    'Open Settings',
  );
  if (action === 'Open Settings') {
    await vscode.commands.executeCommand('workbench.action.openSettings', 'descent.server.path');
  }
}

async function stop() {
  const current = client;
  client = undefined;
  if (current === undefined) return;
  try {
    // `dispose` stops a running server (shutdown, exit) and frees the client; a client whose
    // start failed has nothing to stop and rejects, which is fine here.
    await current.dispose();
  } catch (error) {
    output?.appendLine(`stopping the server: ${error instanceof Error ? error.message : String(error)}`);
  }
}

module.exports = { activate, deactivate };
