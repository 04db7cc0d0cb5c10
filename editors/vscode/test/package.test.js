// Packages the extension with @vscode/vsce (as `npm run package` does) and checks what the .vsix
// holds: the manifest, grammar, language configuration and client, the runtime dependency
// (vscode-languageclient and its own dependencies), and none of the tests or dev dependencies.
'use strict';

const test = require('node:test');
const assert = require('node:assert/strict');
const { spawnSync } = require('node:child_process');
const fs = require('node:fs');
const os = require('node:os');
const path = require('node:path');

const ROOT = path.resolve(__dirname, '..');

/** Why packaging cannot run here, if it cannot: vsce needs node 20 and runs `npm list`. */
function unavailable() {
  const major = Number(process.versions.node.split('.')[0]);
  if (major < 20) return `node ${process.versions.node} is older than the 20 @vscode/vsce needs`;
  const npm = spawnSync('npm', ['--version'], { encoding: 'utf8', shell: process.platform === 'win32' });
  if (npm.status !== 0) return '`npm` is not on PATH (vsce lists the dependencies to ship with it)';
  return null;
}

/** The entry names of a zip file. */
function zipEntries(file) {
  const yauzl = require('yauzl');
  return new Promise((resolve, reject) => {
    yauzl.open(file, { lazyEntries: true }, (err, zip) => {
      if (err) return reject(err);
      const names = [];
      zip.on('entry', (entry) => {
        names.push(entry.fileName);
        zip.readEntry();
      });
      zip.on('end', () => resolve(names));
      zip.on('error', reject);
      zip.readEntry();
    });
  });
}

/** One entry's text. */
function zipText(file, name) {
  const yauzl = require('yauzl');
  return new Promise((resolve, reject) => {
    yauzl.open(file, { lazyEntries: true }, (err, zip) => {
      if (err) return reject(err);
      zip.on('entry', (entry) => {
        if (entry.fileName !== name) return zip.readEntry();
        zip.openReadStream(entry, (e, stream) => {
          if (e) return reject(e);
          const chunks = [];
          stream.on('data', (c) => chunks.push(c));
          stream.on('end', () => {
            zip.close();
            resolve(Buffer.concat(chunks).toString('utf8'));
          });
        });
      });
      zip.on('end', () => reject(new Error(`${name} not in ${file}`)));
      zip.readEntry();
    });
  });
}

test('vsce packages the extension into a .vsix with the client and its dependencies', async (t) => {
  const why = unavailable();
  if (why) return t.skip(why);
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'descent-vsix-'));
  t.after(() => fs.rmSync(dir, { recursive: true, force: true }));
  const out = path.join(dir, 'descent.vsix');
  const vsce = require.resolve('@vscode/vsce/vsce');
  const run = spawnSync(process.execPath, [vsce, 'package', '--allow-missing-repository', '--skip-license', '--out', out], {
    cwd: ROOT,
    encoding: 'utf8',
  });
  assert.equal(run.status, 0, `vsce package failed:\n${run.stdout}${run.stderr}`);
  const entries = await zipEntries(out);
  for (const name of [
    'extension.vsixmanifest',
    'extension/package.json',
    'extension/readme.md',
    'extension/language-configuration.json',
    'extension/syntaxes/descent.tmLanguage.json',
    'extension/src/extension.js',
    'extension/src/server.js',
    'extension/node_modules/vscode-languageclient/package.json',
    'extension/node_modules/vscode-languageclient/lib/node/main.js',
    'extension/node_modules/vscode-languageserver-protocol/package.json',
  ]) {
    assert.ok(entries.includes(name), `${name} is not in the .vsix`);
  }
  for (const prefix of ['extension/test/', 'extension/node_modules/vscode-textmate/', 'extension/node_modules/typescript/', 'extension/node_modules/@vscode/vsce/']) {
    assert.ok(!entries.some((e) => e.startsWith(prefix)), `${prefix} should not be in the .vsix`);
  }
  // The packaged manifest is ours, and every file it names is in the package.
  const manifest = JSON.parse(await zipText(out, 'extension/package.json'));
  assert.equal(manifest.name, 'descent');
  assert.equal(manifest.contributes.languages[0].id, 'descent');
  // `descent lsp` sends one custom semantic token type (compiler/src/lsp/tokens.rs): declared,
  // with a TextMate scope so that themes without semantic colours still colour units.
  assert.deepEqual(manifest.contributes.semanticTokenTypes.map((t) => t.id), ['unit']);
  assert.deepEqual(manifest.contributes.semanticTokenScopes[0].scopes.unit, ['keyword.other.unit.descent']);
  const named = [manifest.main, manifest.contributes.languages[0].configuration, manifest.contributes.grammars[0].path];
  for (const file of named) {
    assert.ok(entries.includes(path.posix.join('extension', file)), `${file} (named by package.json) is not in the .vsix`);
  }
  t.diagnostic(`${entries.length} files, ${fs.statSync(out).size} bytes`);
});
