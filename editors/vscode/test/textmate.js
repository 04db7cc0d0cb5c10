// Loads the extension's TextMate grammar into vscode-textmate (the tokenizer VS Code itself
// uses) with the Oniguruma WebAssembly build VS Code ships, and tokenizes text line by line.
'use strict';

const fs = require('node:fs');
const path = require('node:path');
const vsctm = require('vscode-textmate');
const oniguruma = require('vscode-oniguruma');

const ROOT = path.resolve(__dirname, '..');
const GRAMMAR_PATH = path.join(ROOT, 'syntaxes', 'descent.tmLanguage.json');

let grammarPromise;

/** The `source.descent` grammar, loaded once per process. */
function loadGrammar() {
  if (!grammarPromise) {
    const wasm = fs.readFileSync(require.resolve('vscode-oniguruma/release/onig.wasm'));
    const onigLib = oniguruma.loadWASM(wasm.buffer.slice(wasm.byteOffset, wasm.byteOffset + wasm.byteLength)).then(() => ({
      createOnigScanner: (patterns) => new oniguruma.OnigScanner(patterns),
      createOnigString: (s) => new oniguruma.OnigString(s),
    }));
    const registry = new vsctm.Registry({
      onigLib,
      loadGrammar: async (scopeName) => {
        if (scopeName !== 'source.descent') return null;
        return vsctm.parseRawGrammar(fs.readFileSync(GRAMMAR_PATH, 'utf8'), GRAMMAR_PATH);
      },
    });
    grammarPromise = registry.loadGrammar('source.descent');
  }
  return grammarPromise;
}

/**
 * Tokenizes `text` as VS Code does (one line at a time, the rule stack carried across lines).
 * Returns `{ lines, stack }`: for each line its tokens `{ text, scopes, line, column }` (scopes
 * outermost first, `source.descent` included), and the rule stack after the last line.
 */
function tokenize(grammar, text) {
  let stack = vsctm.INITIAL;
  const lines = text.split(/\r?\n/).map((lineText, line) => {
    const r = grammar.tokenizeLine(lineText, stack);
    stack = r.ruleStack;
    return r.tokens.map((t) => ({
      text: lineText.slice(t.startIndex, t.endIndex),
      scopes: t.scopes,
      line: line + 1,
      column: t.startIndex + 1,
    }));
  });
  return { lines, stack };
}

module.exports = { ROOT, GRAMMAR_PATH, loadGrammar, tokenize, INITIAL: vsctm.INITIAL };
