// Tests of the client (src/extension.js, src/server.js) without VS Code: `vscode` and
// `vscode-languageclient/node` are replaced by recording fakes, so what is checked is the
// extension's own logic — which command it starts, with which options, when it restarts, what
// it says when the server cannot start. That the real APIs are called correctly is checked by
// the type check (test/types.test.js) against their published types.
'use strict';

const test = require('node:test');
const assert = require('node:assert/strict');
const Module = require('node:module');
const path = require('node:path');
const { serverCommand, DEFAULT_SERVER } = require('../src/server');

test('serverCommand: the setting becomes `<program> lsp`', () => {
  const ws = ['/work/mission-repo'];
  const home = '/home/pilot';
  assert.deepEqual(serverCommand(undefined, ws, home), { command: 'descent', args: ['lsp'] });
  assert.equal(DEFAULT_SERVER, 'descent');
  assert.equal(serverCommand('', ws, home).command, 'descent');
  assert.equal(serverCommand('   ', ws, home).command, 'descent');
  assert.equal(serverCommand(42, ws, home).command, 'descent');
  // A bare name is looked up on PATH by the operating system: left alone.
  assert.equal(serverCommand('descent-nightly', ws, home).command, 'descent-nightly');
  assert.equal(serverCommand('/opt/descent/bin/descent', ws, home).command, '/opt/descent/bin/descent');
  assert.equal(serverCommand('~/bin/descent', ws, home).command, path.join(home, 'bin/descent'));
  assert.equal(serverCommand('~', ws, home).command, home);
  // Relative paths with a separator are relative to the first workspace folder.
  assert.equal(serverCommand('./target/release/descent', ws, home).command, path.resolve('/work/mission-repo', 'target/release/descent'));
  assert.equal(serverCommand('target/debug/descent', ['/a', '/b'], home).command, path.resolve('/a', 'target/debug/descent'));
  assert.equal(serverCommand('./descent', [], home).command, './descent');
  assert.equal(serverCommand('  /opt/descent  ', ws, home).command, '/opt/descent');
});

/** Lets the error message (shown without blocking the start queue) be answered. */
const settle = () => new Promise((resolve) => setImmediate(resolve));

/** A fresh fake VS Code and language client, and the extension loaded against them. */
function harness({ settings = { 'server.path': 'descent' }, folders = ['/ws'], failStart = null, choice } = {}) {
  const calls = { errors: [], executed: [], commands: new Map(), configListeners: [], clients: [], watchers: [], channels: [] };
  const disposable = { dispose() {} };
  const vscode = {
    window: {
      createOutputChannel(name) {
        const channel = { name, lines: [], appendLine(line) { this.lines.push(line); }, dispose() {} };
        calls.channels.push(channel);
        return channel;
      },
      async showErrorMessage(message, ...items) {
        calls.errors.push({ message, items });
        return choice;
      },
    },
    commands: {
      registerCommand(id, fn) {
        calls.commands.set(id, fn);
        return disposable;
      },
      async executeCommand(id, ...args) {
        calls.executed.push([id, ...args]);
      },
    },
    workspace: {
      get workspaceFolders() {
        return folders.map((fsPath) => ({ uri: { fsPath } }));
      },
      getConfiguration(section) {
        assert.equal(section, 'descent');
        return { get: (key) => settings[key] };
      },
      onDidChangeConfiguration(listener) {
        calls.configListeners.push(listener);
        return disposable;
      },
      createFileSystemWatcher(glob) {
        const watcher = { glob, dispose() {} };
        calls.watchers.push(watcher);
        return watcher;
      },
    },
  };
  class LanguageClient {
    constructor(id, name, serverOptions, clientOptions) {
      Object.assign(this, { id, name, serverOptions, clientOptions, started: 0, disposed: 0 });
      calls.clients.push(this);
    }
    async start() {
      this.started += 1;
      if (failStart) throw failStart;
    }
    async dispose() {
      this.disposed += 1;
      if (failStart) throw new Error('Client is not running and can\'t be stopped.');
    }
  }
  const languageclient = { LanguageClient, TransportKind: { stdio: 0, ipc: 1, pipe: 2, socket: 3 } };

  // Load a fresh copy of the extension with the fakes in place of the two modules.
  const extensionPath = require.resolve('../src/extension');
  delete require.cache[extensionPath];
  const load = Module._load;
  Module._load = function (request, ...rest) {
    if (request === 'vscode') return vscode;
    if (request === 'vscode-languageclient/node') return languageclient;
    return load.call(this, request, ...rest);
  };
  let extension;
  try {
    extension = require(extensionPath);
  } finally {
    Module._load = load;
  }
  const context = { subscriptions: [] };
  return { extension, context, calls, settings };
}

test('activate starts `descent lsp` over stdio for .descent documents', async () => {
  const h = harness();
  await h.extension.activate(h.context);
  assert.equal(h.calls.clients.length, 1);
  const [client] = h.calls.clients;
  assert.equal(client.id, 'descent', 'the id under which `descent.trace.server` is read');
  assert.equal(client.started, 1);
  const executable = { command: 'descent', args: ['lsp'], transport: 0 };
  assert.deepEqual(client.serverOptions, { run: executable, debug: executable });
  assert.deepEqual(client.clientOptions.documentSelector, [
    { scheme: 'file', language: 'descent' },
    { scheme: 'untitled', language: 'descent' },
  ]);
  // Imported files changed on disk are reported to the server.
  assert.equal(h.calls.watchers.length, 1);
  assert.equal(h.calls.watchers[0].glob, '**/*.descent');
  assert.equal(client.clientOptions.synchronize.fileEvents, h.calls.watchers[0]);
  assert.equal(client.clientOptions.outputChannel, h.calls.channels[0]);
  assert.equal(h.calls.channels[0].name, 'descent');
  assert.ok(h.calls.commands.has('descent.restartServer'));
  // The channel, the watcher, the command and the settings listener are disposed with the extension.
  assert.equal(h.context.subscriptions.length, 4);
  assert.deepEqual(h.calls.errors, []);
});

test('the server path comes from `descent.server.path`, relative to the workspace', async () => {
  const h = harness({ settings: { 'server.path': './target/debug/descent' }, folders: ['/ws'] });
  await h.extension.activate(h.context);
  assert.equal(h.calls.clients[0].serverOptions.run.command, path.resolve('/ws', 'target/debug/descent'));
  assert.deepEqual(h.calls.clients[0].serverOptions.run.args, ['lsp']);
});

test('the restart command stops the server and starts a new one with the current setting', async () => {
  const h = harness();
  await h.extension.activate(h.context);
  h.settings['server.path'] = '/opt/descent';
  await h.calls.commands.get('descent.restartServer')();
  assert.equal(h.calls.clients.length, 2);
  assert.equal(h.calls.clients[0].disposed, 1);
  assert.equal(h.calls.clients[1].started, 1);
  assert.equal(h.calls.clients[1].serverOptions.run.command, '/opt/descent');
  // Two restarts at once run one after the other: each old client is stopped exactly once.
  await Promise.all([h.calls.commands.get('descent.restartServer')(), h.calls.commands.get('descent.restartServer')()]);
  assert.equal(h.calls.clients.length, 4);
  assert.deepEqual(h.calls.clients.map((c) => c.disposed), [1, 1, 1, 0]);
  assert.deepEqual(h.calls.clients.map((c) => c.started), [1, 1, 1, 1]);
});

test('changing `descent.server.path` restarts the server; other settings do not', async () => {
  const h = harness();
  await h.extension.activate(h.context);
  const [listener] = h.calls.configListeners;
  await listener({ affectsConfiguration: (section) => section === 'editor.fontSize' });
  await h.extension.deactivate(); // waits for any queued restart
  assert.equal(h.calls.clients.length, 1);

  const h2 = harness();
  await h2.extension.activate(h2.context);
  h2.settings['server.path'] = 'descent-dev';
  await h2.calls.configListeners[0]({ affectsConfiguration: (section) => section === 'descent.server.path' });
  await h2.extension.deactivate();
  assert.equal(h2.calls.clients.length, 2);
  assert.equal(h2.calls.clients[1].serverOptions.run.command, 'descent-dev');
  assert.equal(h2.calls.clients[1].disposed, 1, 'deactivate stops the restarted server');
});

test('a server that cannot start gets an error naming the command and the setting', async () => {
  const error = Object.assign(new Error('spawn descent ENOENT'), { code: 'ENOENT' });
  const h = harness({ failStart: error, choice: 'Open Settings' });
  await h.extension.activate(h.context); // does not throw: the extension stays usable
  await settle();
  assert.equal(h.calls.errors.length, 1);
  const [{ message, items }] = h.calls.errors;
  assert.match(message, /`descent lsp`/);
  assert.match(message, /spawn descent ENOENT/);
  assert.match(message, /descent\.server\.path/);
  assert.deepEqual(items, ['Open Settings']);
  assert.deepEqual(h.calls.executed, [['workbench.action.openSettings', 'descent.server.path']]);
  assert.match(h.calls.channels[0].lines.join('\n'), /could not start `descent lsp`/);
  // A restart after a failed start disposes the failed client without throwing.
  await h.calls.commands.get('descent.restartServer')();
  assert.equal(h.calls.clients.length, 2);
  assert.equal(h.calls.clients[0].disposed, 1);
});

test('dismissing the error opens nothing', async () => {
  const h = harness({ failStart: new Error('spawn descent ENOENT'), choice: undefined });
  await h.extension.activate(h.context);
  await settle();
  assert.equal(h.calls.errors.length, 1);
  assert.deepEqual(h.calls.executed, []);
});

test('deactivate stops the server', async () => {
  const h = harness();
  await h.extension.activate(h.context);
  await h.extension.deactivate();
  assert.equal(h.calls.clients[0].disposed, 1);
  await h.extension.deactivate(); // twice is harmless
  assert.equal(h.calls.clients[0].disposed, 1);
});
