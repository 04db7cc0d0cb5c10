// Type-checks the plain-JavaScript client (`// @ts-check`) against @types/vscode and
// vscode-languageclient's own declarations: the fakes of client.test.js cannot notice a call
// the real APIs do not have, this can.
'use strict';

const test = require('node:test');
const assert = require('node:assert/strict');
const { spawnSync } = require('node:child_process');
const path = require('node:path');

const ROOT = path.resolve(__dirname, '..');

test('src/*.js type-checks against the VS Code and language-client APIs', () => {
  const tsc = require.resolve('typescript/bin/tsc');
  const run = spawnSync(process.execPath, [tsc, '-p', path.join(ROOT, 'jsconfig.json')], { cwd: ROOT, encoding: 'utf8' });
  assert.equal(run.status, 0, `tsc failed:\n${run.stdout}${run.stderr}`);
});
