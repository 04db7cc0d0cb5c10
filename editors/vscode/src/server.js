// @ts-check
// Which program the client starts: the `descent.server.path` setting turned into a command line.
// Kept free of the `vscode` module so that the node tests can check it directly.
'use strict';

const os = require('node:os');
const path = require('node:path');

/** The default `descent.server.path`: the `descent` binary on `PATH`. */
const DEFAULT_SERVER = 'descent';

/**
 * The command that runs the language server: `<program> lsp`, spoken to over stdio.
 *
 * - empty or unset: `descent`, looked up on `PATH` by the operating system;
 * - `~` or `~/…`: under the home directory;
 * - a relative path with a separator (`./target/release/descent`): against the first
 *   workspace folder (left as is when no folder is open);
 * - anything else (a bare name, an absolute path): as written.
 *
 * @param {unknown} configured the setting's value
 * @param {readonly string[]} workspaceFolders file-system paths of the open folders, first first
 * @param {string} [home] the home directory (the tests pass their own)
 * @returns {{ command: string, args: string[] }}
 */
function serverCommand(configured, workspaceFolders, home = os.homedir()) {
  let program = typeof configured === 'string' ? configured.trim() : '';
  if (program === '') {
    program = DEFAULT_SERVER;
  } else if (program === '~' || program.startsWith('~/') || program.startsWith('~\\')) {
    program = path.join(home, program.slice(1));
  } else if (!path.isAbsolute(program) && /[\\/]/.test(program) && workspaceFolders.length > 0) {
    program = path.resolve(workspaceFolders[0], program);
  }
  return { command: program, args: ['lsp'] };
}

module.exports = { DEFAULT_SERVER, serverCommand };
