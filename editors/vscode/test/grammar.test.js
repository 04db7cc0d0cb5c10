// Tests of the TextMate grammar (syntaxes/descent.tmLanguage.json) with vscode-textmate, the
// tokenizer VS Code runs:
//
// 1. small snippets, every token's text and innermost scope asserted in order;
// 2. every scope the grammar can produce is asserted by some snippet (so no token class is
//    untested, and a new one fails here until a snippet shows it);
// 3. every line of every shipped `.descent` file (missions/, the prelude) and of the v2 fixture
//    tokenizes without an `invalid` scope, and every block the grammar opens is closed;
// 4. agreement with the compiler: its prelude names are highlighted as such, and, when `cargo
//    test` passes the compiler's facts (DESCENT_LANGUAGE_FACTS, written by
//    tests/tests/vscode_extension.rs), every built-in function of the checker, reserved word
//    and unit of the parser is highlighted as one, and the unit tokens of the shipped files
//    are exactly the parser's unit spans.
'use strict';

const test = require('node:test');
const assert = require('node:assert/strict');
const fs = require('node:fs');
const path = require('node:path');
const { ROOT, loadGrammar, tokenize } = require('./textmate');

/** The repository (the extension lives in editors/vscode). */
const REPO = path.resolve(ROOT, '..', '..');

/** Every scope asserted by a snippet, for the coverage test (2). */
const asserted = new Set();

const S = '.descent';

/** Non-blank tokens of `src` as `[text, innermost scope]`, lines joined. */
async function tokens(src) {
  const { lines } = tokenize(await loadGrammar(), src);
  return lines.flat().filter((t) => t.text.trim() !== '');
}

/**
 * Asserts the non-blank tokens of `src`, in order: each expected entry is `[text, scope]` with
 * the scope written without its `.descent` suffix. `inside` lists `[text, scope]` pairs where a
 * token with that text must also carry the (outer) scope, for the `meta.*` scopes.
 */
async function check(src, expected, inside = []) {
  const got = await tokens(src);
  const actual = got.map((t) => [t.text, t.scopes[t.scopes.length - 1]]);
  const want = expected.map(([text, scope]) => [text, scope + S]);
  assert.deepEqual(actual, want, `tokens of ${JSON.stringify(src)}`);
  for (const [, scope] of want) asserted.add(scope);
  for (const [text, scope] of inside) {
    const token = got.find((t) => t.text === text);
    assert.ok(token, `no token ${JSON.stringify(text)} in ${JSON.stringify(src)}`);
    assert.ok(token.scopes.includes(scope + S), `${JSON.stringify(text)} in ${JSON.stringify(src)} has ${token.scopes.join(' ')}, not ${scope}${S}`);
    asserted.add(scope + S);
  }
}

// --- 1. Snippets ---------------------------------------------------------------------------

test('comments and doc comments', async () => {
  await check('// plain comment', [['//', 'punctuation.definition.comment'], [' plain comment', 'comment.line.double-slash']]);
  await check('/// Documents `thrust_max`.', [
    ['///', 'punctuation.definition.comment'], [' Documents ', 'comment.line.documentation'],
    ['`thrust_max`', 'markup.inline.raw'], ['.', 'comment.line.documentation'],
  ], [['///', 'comment.line.documentation']]);
  // `////` is a plain comment, as in Rust and in the parser's scan (dsl/src/lex.rs).
  await check('//// not a doc', [['//', 'punctuation.definition.comment'], ['// not a doc', 'comment.line.double-slash']]);
  await check('const a = 1 // after code', [
    ['const', 'storage.type.const'], ['a', 'variable.other.constant'], ['=', 'keyword.operator.assignment'],
    ['1', 'constant.numeric'], ['//', 'punctuation.definition.comment'], [' after code', 'comment.line.double-slash'],
  ]);
});

test('import, strings and units nondimensional', async () => {
  await check('import "lib/mars.descent"', [
    ['import', 'keyword.control.import'], ['"', 'punctuation.definition.string.begin'],
    ['lib/mars.descent', 'string.quoted.double'], ['"', 'punctuation.definition.string.end'],
  ]);
  await check('import "a\\"b"', [
    ['import', 'keyword.control.import'], ['"', 'punctuation.definition.string.begin'], ['a', 'string.quoted.double'],
    ['\\"', 'constant.character.escape'], ['b', 'string.quoted.double'], ['"', 'punctuation.definition.string.end'],
  ]);
  // E0102: no closing quote on the line.
  await check('import "lib/mars.descent', [['import', 'keyword.control.import'], ['"lib/mars.descent', 'invalid.illegal.unterminated-string']]);
  await check('units nondimensional', [['units', 'keyword.other.units'], ['nondimensional', 'constant.language.units']]);
});

test('numbers and the units right after them', async () => {
  const konst = (name) => [['const', 'storage.type.const'], [name, 'variable.other.constant'], ['=', 'keyword.operator.assignment']];
  await check('const g_e = 9.807 m/s^2;', [...konst('g_e'), ['9.807', 'constant.numeric'], ['m/s^2', 'keyword.other.unit'], [';', 'punctuation.terminator.statement']]);
  await check('const a = 4.53e-4 s/m', [...konst('a'), ['4.53e-4', 'constant.numeric'], ['s/m', 'keyword.other.unit']]);
  await check('const a = 1e4', [...konst('a'), ['1e4', 'constant.numeric']]);
  await check('const a = 2 kg*m^2', [...konst('a'), ['2', 'constant.numeric'], ['kg*m^2', 'keyword.other.unit']]);
  await check('const a = 1 m^-1', [...konst('a'), ['1', 'constant.numeric'], ['m^-1', 'keyword.other.unit']]);
  await check('const a = 80 %', [...konst('a'), ['80', 'constant.numeric'], ['%', 'keyword.other.unit']]);
  await check('const a = 0%', [...konst('a'), ['0', 'constant.numeric'], ['%', 'keyword.other.unit']]);
  await check('const a = 10 ms', [...konst('a'), ['10', 'constant.numeric'], ['ms', 'keyword.other.unit']]);
  // Juxtaposition is not a product: `225 s * g_e` is 225 seconds times g_e.
  await check('const a = 225 s * g_e', [...konst('a'), ['225', 'constant.numeric'], ['s', 'keyword.other.unit'], ['*', 'keyword.operator.arithmetic'], ['g_e', 'variable.other']]);
  // A vector literal carries one unit after its `]`.
  await check('const a = [2000, 0, -1500] m', [
    ...konst('a'), ['[', 'punctuation.section.brackets.begin'], ['2000', 'constant.numeric'], [',', 'punctuation.separator.comma'],
    ['0', 'constant.numeric'], [',', 'punctuation.separator.comma'], ['-', 'keyword.operator.arithmetic'], ['1500', 'constant.numeric'],
    [']', 'punctuation.section.brackets.end'], ['m', 'keyword.other.unit'],
  ], [['2000', 'meta.vector'], ['m', 'meta.vector']]);
  // Units only right after a literal: not after a name, an index or a `)`, never on the next line.
  await check('const a = q[1] m', [
    ...konst('a'), ['q', 'variable.other'], ['[', 'punctuation.section.brackets.begin'], ['1', 'constant.numeric'],
    [']', 'punctuation.section.brackets.end'], ['m', 'variable.other'],
  ], [['1', 'meta.index']]);
  await check('const a = 3\nm = 2', [...konst('a'), ['3', 'constant.numeric'], ['m', 'variable.other'], ['=', 'keyword.operator.comparison'], ['2', 'constant.numeric']]);
  // A word that is not a unit (E0103 for the parser) stays a name.
  await check('const a = 3 furlongs', [...konst('a'), ['3', 'constant.numeric'], ['furlongs', 'variable.other']]);
  // `0..1` is 0, `..`, 1.
  await check('const a = 0..1', [...konst('a'), ['0', 'constant.numeric'], ['..', 'keyword.operator.range'], ['1', 'constant.numeric']]);
});

test('malformed numbers and units are invalid', async () => {
  const konst = [['const', 'storage.type.const'], ['a', 'variable.other.constant'], ['=', 'keyword.operator.assignment']];
  for (const bad of ['1e', '2.5e+', '3.', '.5']) {
    await check(`const a = ${bad}`, [...konst, [bad, 'invalid.illegal.number']]);
  }
  // E0105: a tight `/` or `*` must be followed by a unit; E0108: integer exponents only.
  await check('const a = 3 m/x', [...konst, ['3', 'constant.numeric'], ['m', 'keyword.other.unit'], ['/x', 'invalid.illegal.unit']]);
  await check('const a = 3 m/ s', [...konst, ['3', 'constant.numeric'], ['m', 'keyword.other.unit'], ['/', 'invalid.illegal.unit'], ['s', 'variable.other']]);
  await check('const a = 2 m^1.5', [...konst, ['2', 'constant.numeric'], ['m', 'keyword.other.unit'], ['^1.5', 'invalid.illegal.unit']]);
  await check('const a = [1, 2] m/', [
    ...konst, ['[', 'punctuation.section.brackets.begin'], ['1', 'constant.numeric'], [',', 'punctuation.separator.comma'],
    ['2', 'constant.numeric'], [']', 'punctuation.section.brackets.end'], ['m', 'keyword.other.unit'], ['/', 'invalid.illegal.unit'],
  ]);
});

test('records: body and vehicle fields', async () => {
  await check('body Mars { gravity = [0, 0, -3.7114] m/s^2 }', [
    ['body', 'storage.type.body'], ['Mars', 'entity.name.type.body'], ['{', 'punctuation.section.block.begin'],
    ['gravity', 'entity.name.variable.field'], ['=', 'keyword.operator.assignment'], ['[', 'punctuation.section.brackets.begin'],
    ['0', 'constant.numeric'], [',', 'punctuation.separator.comma'], ['0', 'constant.numeric'], [',', 'punctuation.separator.comma'],
    ['-', 'keyword.operator.arithmetic'], ['3.7114', 'constant.numeric'], [']', 'punctuation.section.brackets.end'],
    ['m/s^2', 'keyword.other.unit'], ['}', 'punctuation.section.block.end'],
  ], [['gravity', 'meta.block.record']]);
  await check('vehicle Lander {\n    isp = 225 s\n    alpha = 1 / (isp * g0 * cos(cant))\n}', [
    ['vehicle', 'storage.type.vehicle'], ['Lander', 'entity.name.type.vehicle'], ['{', 'punctuation.section.block.begin'],
    ['isp', 'entity.name.variable.field'], ['=', 'keyword.operator.assignment'], ['225', 'constant.numeric'], ['s', 'keyword.other.unit'],
    ['alpha', 'entity.name.variable.field'], ['=', 'keyword.operator.assignment'], ['1', 'constant.numeric'], ['/', 'keyword.operator.arithmetic'],
    ['(', 'punctuation.section.parens.begin'], ['isp', 'variable.other'], ['*', 'keyword.operator.arithmetic'], ['g0', 'support.constant.prelude'],
    ['*', 'keyword.operator.arithmetic'], ['cos', 'support.function.builtin'], ['(', 'punctuation.section.arguments.begin'],
    ['cant', 'variable.other'], [')', 'punctuation.section.arguments.end'], [')', 'punctuation.section.parens.end'],
    ['}', 'punctuation.section.block.end'],
  ], [['g0', 'meta.group'], ['cant', 'meta.function-call']]);
  // The `{` on the next line: the header is still highlighted.
  await check('vehicle Lander\n{ }', [['vehicle', 'storage.type.vehicle'], ['Lander', 'entity.name.type.vehicle'], ['{', 'punctuation.section.block.begin'], ['}', 'punctuation.section.block.end']]);
});

test('models: params, states, controls, lets, der, outputs and types', async () => {
  await check('model point_mass {', [['model', 'storage.type.model'], ['point_mass', 'entity.name.type.model'], ['{', 'punctuation.section.block.begin']]);
  await check('param g: vec3[m/s^2]', [
    ['param', 'keyword.other.param'], ['g', 'entity.name.variable.param'], [':', 'punctuation.separator.type'], ['vec3', 'support.type.primitive'],
    ['[', 'punctuation.section.brackets.begin'], ['m/s^2', 'keyword.other.unit'], [']', 'punctuation.section.brackets.end'],
  ]);
  await check('state q: quat', [['state', 'keyword.other.state'], ['q', 'entity.name.variable.state'], [':', 'punctuation.separator.type'], ['quat', 'support.type.primitive']]);
  await check('control T: vec3[N]', [
    ['control', 'keyword.other.control'], ['T', 'entity.name.variable.control'], [':', 'punctuation.separator.type'], ['vec3', 'support.type.primitive'],
    ['[', 'punctuation.section.brackets.begin'], ['N', 'keyword.other.unit'], [']', 'punctuation.section.brackets.end'],
  ]);
  await check('param J: mat3[kg*m^2]', [
    ['param', 'keyword.other.param'], ['J', 'entity.name.variable.param'], [':', 'punctuation.separator.type'], ['mat3', 'support.type.primitive'],
    ['[', 'punctuation.section.brackets.begin'], ['kg*m^2', 'keyword.other.unit'], [']', 'punctuation.section.brackets.end'],
  ]);
  // An unknown type name (E0107 for the parser) and spaces inside a type's unit (E0105).
  await check('state x: vector3', [['state', 'keyword.other.state'], ['x', 'entity.name.variable.state'], [':', 'punctuation.separator.type'], ['vector3', 'entity.name.type']]);
  await check('state v: vec3[m / s]', [
    ['state', 'keyword.other.state'], ['v', 'entity.name.variable.state'], [':', 'punctuation.separator.type'], ['vec3', 'support.type.primitive'],
    ['[', 'punctuation.section.brackets.begin'], ['m / s', 'invalid.illegal.unit'], [']', 'punctuation.section.brackets.end'],
  ]);
  await check('let a = T / m + g', [
    ['let', 'keyword.other.let'], ['a', 'entity.name.variable.let'], ['=', 'keyword.operator.assignment'], ['T', 'variable.other'],
    ['/', 'keyword.operator.arithmetic'], ['m', 'variable.other'], ['+', 'keyword.operator.arithmetic'], ['g', 'variable.other'],
  ]);
  await check('der q = 0.5 * omega(w) * q', [
    ['der', 'keyword.other.der'], ['q', 'variable.other.state'], ['=', 'keyword.operator.assignment'], ['0.5', 'constant.numeric'],
    ['*', 'keyword.operator.arithmetic'], ['omega', 'support.function.builtin'], ['(', 'punctuation.section.arguments.begin'], ['w', 'variable.other'],
    [')', 'punctuation.section.arguments.end'], ['*', 'keyword.operator.arithmetic'], ['q', 'variable.other'],
  ]);
  await check('output fuel = initial(m) - final(m)', [
    ['output', 'keyword.other.output'], ['fuel', 'entity.name.variable.output'], ['=', 'keyword.operator.assignment'],
    ['initial', 'support.function.builtin'], ['(', 'punctuation.section.arguments.begin'], ['m', 'variable.other'], [')', 'punctuation.section.arguments.end'],
    ['-', 'keyword.operator.arithmetic'], ['final', 'support.function.builtin'], ['(', 'punctuation.section.arguments.begin'], ['m', 'variable.other'],
    [')', 'punctuation.section.arguments.end'],
  ]);
});

test('def: parameters and defaults', async () => {
  await check('def glide_slope(r, angle, apex = final(r)) =\n    altitude(r - apex) >= 0', [
    ['def', 'storage.type.def'], ['glide_slope', 'entity.name.function'], ['(', 'punctuation.section.parameters.begin'],
    ['r', 'variable.parameter'], [',', 'punctuation.separator.comma'], ['angle', 'variable.parameter'], [',', 'punctuation.separator.comma'],
    ['apex', 'variable.parameter'], ['=', 'keyword.operator.assignment'], ['final', 'support.function.builtin'],
    ['(', 'punctuation.section.arguments.begin'], ['r', 'variable.other'], [')', 'punctuation.section.arguments.end'],
    [')', 'punctuation.section.parameters.end'], ['=', 'keyword.operator.assignment'],
    ['altitude', 'support.function.builtin'], ['(', 'punctuation.section.arguments.begin'], ['r', 'variable.other'], ['-', 'keyword.operator.arithmetic'],
    ['apex', 'variable.other'], [')', 'punctuation.section.arguments.end'], ['>=', 'keyword.operator.comparison'], ['0', 'constant.numeric'],
  ], [['angle', 'meta.function.parameters']]);
});

test('missions: statements, conditions, objectives, constraints and settings', async () => {
  await check('mission Fig7 {', [['mission', 'storage.type.mission'], ['Fig7', 'entity.name.type.mission'], ['{', 'punctuation.section.block.begin']]);
  await check('model point_mass(g = Mars.gravity, alpha = 5e-4 s/m)', [
    ['model', 'keyword.other.model'], ['point_mass', 'entity.name.type.model'], ['(', 'punctuation.section.arguments.begin'],
    ['g', 'variable.parameter.named-argument'], ['=', 'keyword.operator.assignment'], ['Mars', 'variable.other.object'], ['.', 'punctuation.accessor'],
    ['gravity', 'variable.other.property'], [',', 'punctuation.separator.comma'], ['alpha', 'variable.parameter.named-argument'],
    ['=', 'keyword.operator.assignment'], ['5e-4', 'constant.numeric'], ['s/m', 'keyword.other.unit'], [')', 'punctuation.section.arguments.end'],
  ], [['gravity', 'meta.function-call.model']]);
  await check('model my_model', [['model', 'keyword.other.model'], ['my_model', 'entity.name.type.model']]);
  await check('frame up = x', [['frame', 'keyword.other.frame'], ['up', 'variable.other.property.key'], ['=', 'keyword.operator.assignment'], ['x', 'constant.language.axis']]);
  await check('input v0 = [100, 0, -75] m/s', [
    ['input', 'keyword.other.input'], ['v0', 'entity.name.variable.input'], ['=', 'keyword.operator.assignment'], ['[', 'punctuation.section.brackets.begin'],
    ['100', 'constant.numeric'], [',', 'punctuation.separator.comma'], ['0', 'constant.numeric'], [',', 'punctuation.separator.comma'],
    ['-', 'keyword.operator.arithmetic'], ['75', 'constant.numeric'], [']', 'punctuation.section.brackets.end'], ['m/s', 'keyword.other.unit'],
  ]);
  await check('initial { r = r0 }', [['initial', 'keyword.other.initial'], ['{', 'punctuation.section.block.begin'], ['r', 'variable.other'], ['=', 'keyword.operator.comparison'], ['r0', 'variable.other'], ['}', 'punctuation.section.block.end']]);
  await check('final { m >= Lander.dry_mass }', [
    ['final', 'keyword.other.final'], ['{', 'punctuation.section.block.begin'], ['m', 'variable.other'], ['>=', 'keyword.operator.comparison'],
    ['Lander', 'variable.other.object'], ['.', 'punctuation.accessor'], ['dry_mass', 'variable.other.property'], ['}', 'punctuation.section.block.end'],
  ]);
  await check('minimize fuel\nthen maximize tf', [['minimize', 'keyword.other.minimize'], ['fuel', 'variable.other'], ['then', 'keyword.other.then'], ['maximize', 'keyword.other.maximize'], ['tf', 'variable.language']]);
  await check('subject to {', [['subject', 'keyword.other.subject'], ['to', 'keyword.other.to'], ['{', 'punctuation.section.block.begin']]);
  await check('norm(T) in 0.3 .. 5', [
    ['norm', 'support.function.builtin'], ['(', 'punctuation.section.arguments.begin'], ['T', 'variable.other'], [')', 'punctuation.section.arguments.end'],
    ['in', 'keyword.operator.in'], ['0.3', 'constant.numeric'], ['..', 'keyword.operator.range'], ['5', 'constant.numeric'],
  ]);
  await check('glide_slope(r, 12 deg, apex = [900, 0, 150] m)', [
    ['glide_slope', 'support.function.prelude'], ['(', 'punctuation.section.arguments.begin'], ['r', 'variable.other'], [',', 'punctuation.separator.comma'],
    ['12', 'constant.numeric'], ['deg', 'keyword.other.unit'], [',', 'punctuation.separator.comma'], ['apex', 'variable.parameter.named-argument'],
    ['=', 'keyword.operator.assignment'], ['[', 'punctuation.section.brackets.begin'], ['900', 'constant.numeric'], [',', 'punctuation.separator.comma'],
    ['0', 'constant.numeric'], [',', 'punctuation.separator.comma'], ['150', 'constant.numeric'], [']', 'punctuation.section.brackets.end'],
    ['m', 'keyword.other.unit'], [')', 'punctuation.section.arguments.end'],
  ], [['apex', 'meta.function-call']]);
  await check('during 0% .. 50% { altitude(r) >= 0.3 * horizontal(r).x + 50 m }', [
    ['during', 'keyword.other.during'], ['0', 'constant.numeric'], ['%', 'keyword.other.unit'], ['..', 'keyword.operator.range'], ['50', 'constant.numeric'],
    ['%', 'keyword.other.unit'], ['{', 'punctuation.section.block.begin'], ['altitude', 'support.function.builtin'], ['(', 'punctuation.section.arguments.begin'],
    ['r', 'variable.other'], [')', 'punctuation.section.arguments.end'], ['>=', 'keyword.operator.comparison'], ['0.3', 'constant.numeric'],
    ['*', 'keyword.operator.arithmetic'], ['horizontal', 'support.function.builtin'], ['(', 'punctuation.section.arguments.begin'], ['r', 'variable.other'],
    [')', 'punctuation.section.arguments.end'], ['.', 'punctuation.accessor'], ['x', 'variable.other.property.swizzle'], ['+', 'keyword.operator.arithmetic'],
    ['50', 'constant.numeric'], ['m', 'keyword.other.unit'], ['}', 'punctuation.section.block.end'],
  ]);
  await check('tilt(q, 90 deg)   my_limit(T)', [
    ['tilt', 'support.function.prelude'], ['(', 'punctuation.section.arguments.begin'], ['q', 'variable.other'], [',', 'punctuation.separator.comma'],
    ['90', 'constant.numeric'], ['deg', 'keyword.other.unit'], [')', 'punctuation.section.arguments.end'],
    ['my_limit', 'entity.name.function.call'], ['(', 'punctuation.section.arguments.begin'], ['T', 'variable.other'], [')', 'punctuation.section.arguments.end'],
  ]);
  await check('t < tau and up.x > 0 or v[0] <= 1 ^ 2', [
    ['t', 'variable.language'], ['<', 'keyword.operator.comparison'], ['tau', 'variable.language'], ['and', 'keyword.operator.logical'],
    ['up', 'variable.language'], ['.', 'punctuation.accessor'], ['x', 'variable.other.property.swizzle'], ['>', 'keyword.operator.comparison'],
    ['0', 'constant.numeric'], ['or', 'keyword.operator.logical'], ['v', 'variable.other'], ['[', 'punctuation.section.brackets.begin'],
    ['0', 'constant.numeric'], [']', 'punctuation.section.brackets.end'], ['<=', 'keyword.operator.comparison'], ['1', 'constant.numeric'],
    ['^', 'keyword.operator.arithmetic'], ['2', 'constant.numeric'],
  ]);
  await check('horizon { step = 1 s   time = search(20 s .. 150 s)   method = trapezoid }', [
    ['horizon', 'keyword.other.horizon'], ['{', 'punctuation.section.block.begin'], ['step', 'variable.other.property.key'], ['=', 'keyword.operator.assignment'],
    ['1', 'constant.numeric'], ['s', 'keyword.other.unit'], ['time', 'variable.other.property.key'], ['=', 'keyword.operator.assignment'],
    ['search', 'support.function.horizon'], ['(', 'punctuation.section.arguments.begin'], ['20', 'constant.numeric'], ['s', 'keyword.other.unit'],
    ['..', 'keyword.operator.range'], ['150', 'constant.numeric'], ['s', 'keyword.other.unit'], [')', 'punctuation.section.arguments.end'],
    ['method', 'variable.other.property.key'], ['=', 'keyword.operator.assignment'], ['trapezoid', 'constant.language.method'], ['}', 'punctuation.section.block.end'],
  ], [['step', 'meta.block.settings']]);
  await check('time = free(guess = 70 s)', [
    ['time', 'variable.other'], ['=', 'keyword.operator.comparison'], ['free', 'support.function.horizon'], ['(', 'punctuation.section.arguments.begin'],
    ['guess', 'variable.parameter.named-argument'], ['=', 'keyword.operator.assignment'], ['70', 'constant.numeric'], ['s', 'keyword.other.unit'],
    [')', 'punctuation.section.arguments.end'],
  ]);
  await check('convexify lossless', [['convexify', 'keyword.other.convexify'], ['lossless', 'constant.language.convexify']]);
  await check('convexify successive { iterations = 30 }', [
    ['convexify', 'keyword.other.convexify'], ['successive', 'constant.language.convexify'], ['{', 'punctuation.section.block.begin'],
    ['iterations', 'variable.other.property.key'], ['=', 'keyword.operator.assignment'], ['30', 'constant.numeric'], ['}', 'punctuation.section.block.end'],
  ], [['iterations', 'meta.block.settings']]);
  await check('solver { verbose = true }', [
    ['solver', 'keyword.other.solver'], ['{', 'punctuation.section.block.begin'], ['verbose', 'variable.other.property.key'],
    ['=', 'keyword.operator.assignment'], ['true', 'constant.language.boolean'], ['}', 'punctuation.section.block.end'],
  ]);
  await check('guess { tf = 72 s }', [
    ['guess', 'keyword.other.guess'], ['{', 'punctuation.section.block.begin'], ['tf', 'variable.other.property.key'],
    ['=', 'keyword.operator.assignment'], ['72', 'constant.numeric'], ['s', 'keyword.other.unit'], ['}', 'punctuation.section.block.end'],
  ]);
});

test('v2: tables', async () => {
  await check('table TitanWind(h: m) -> vec3[m/s] {\n    0 m   => [0.3, 1.0, 0]\n}', [
    ['table', 'storage.type.table'], ['TitanWind', 'entity.name.function.table'], ['(', 'punctuation.section.parameters.begin'],
    ['h', 'variable.parameter'], [':', 'punctuation.separator.type'], ['m', 'keyword.other.unit'], [')', 'punctuation.section.parameters.end'],
    ['->', 'punctuation.separator.type'], ['vec3', 'support.type.primitive'], ['[', 'punctuation.section.brackets.begin'], ['m/s', 'keyword.other.unit'],
    [']', 'punctuation.section.brackets.end'], ['{', 'punctuation.section.block.begin'],
    ['0', 'constant.numeric'], ['m', 'keyword.other.unit'], ['=>', 'keyword.operator.arrow'], ['[', 'punctuation.section.brackets.begin'],
    ['0.3', 'constant.numeric'], [',', 'punctuation.separator.comma'], ['1.0', 'constant.numeric'], [',', 'punctuation.separator.comma'],
    ['0', 'constant.numeric'], [']', 'punctuation.section.brackets.end'], ['}', 'punctuation.section.block.end'],
  ], [['h', 'meta.function.parameters']]);
  await check('table Gusts(t: s, hold = zero) -> vec2[m/s] { }', [
    ['table', 'storage.type.table'], ['Gusts', 'entity.name.function.table'], ['(', 'punctuation.section.parameters.begin'], ['t', 'variable.parameter'],
    [':', 'punctuation.separator.type'], ['s', 'keyword.other.unit'], [',', 'punctuation.separator.comma'], ['hold', 'variable.parameter.named-argument'],
    ['=', 'keyword.operator.assignment'], ['zero', 'variable.other'], [')', 'punctuation.section.parameters.end'], ['->', 'punctuation.separator.type'],
    ['vec2', 'support.type.primitive'], ['[', 'punctuation.section.brackets.begin'], ['m/s', 'keyword.other.unit'], [']', 'punctuation.section.brackets.end'],
    ['{', 'punctuation.section.block.begin'], ['}', 'punctuation.section.block.end'],
  ]);
});

test('v2: simulations, draws and records', async () => {
  await check([
    'simulation Fig7Loop {',
    '    mission Fig7',
    '    truth point_mass(g = Mars.gravity)',
    '    step = 10 ms',
    '    control pid { rate = 20 Hz }',
    '    replan { every = 5 s }',
    '    errors { thrust_noise ~ normal(100 N, 25 N) per step }',
    '    record { fuel   landing_error = norm(final(r)) }',
    '}',
  ].join('\n'), [
    ['simulation', 'storage.type.simulation'], ['Fig7Loop', 'entity.name.type.simulation'], ['{', 'punctuation.section.block.begin'],
    ['mission', 'keyword.other.mission'], ['Fig7', 'entity.name.type.mission'],
    ['truth', 'keyword.other.truth'], ['point_mass', 'entity.name.type.model'], ['(', 'punctuation.section.arguments.begin'],
    ['g', 'variable.parameter.named-argument'], ['=', 'keyword.operator.assignment'], ['Mars', 'variable.other.object'], ['.', 'punctuation.accessor'],
    ['gravity', 'variable.other.property'], [')', 'punctuation.section.arguments.end'],
    ['step', 'variable.other.property.key'], ['=', 'keyword.operator.assignment'], ['10', 'constant.numeric'], ['ms', 'keyword.other.unit'],
    ['control', 'keyword.other.control'], ['pid', 'constant.language.control'], ['{', 'punctuation.section.block.begin'],
    ['rate', 'variable.other.property.key'], ['=', 'keyword.operator.assignment'], ['20', 'constant.numeric'], ['Hz', 'keyword.other.unit'],
    ['}', 'punctuation.section.block.end'],
    ['replan', 'keyword.other.replan'], ['{', 'punctuation.section.block.begin'], ['every', 'variable.other.property.key'],
    ['=', 'keyword.operator.assignment'], ['5', 'constant.numeric'], ['s', 'keyword.other.unit'], ['}', 'punctuation.section.block.end'],
    ['errors', 'keyword.other.errors'], ['{', 'punctuation.section.block.begin'], ['thrust_noise', 'variable.other'], ['~', 'keyword.operator.distribution'],
    ['normal', 'support.function.distribution'], ['(', 'punctuation.section.arguments.begin'], ['100', 'constant.numeric'], ['N', 'keyword.other.unit'],
    [',', 'punctuation.separator.comma'], ['25', 'constant.numeric'], ['N', 'keyword.other.unit'], [')', 'punctuation.section.arguments.end'],
    ['per', 'keyword.other.per'], ['step', 'keyword.other.step'], ['}', 'punctuation.section.block.end'],
    ['record', 'keyword.other.record'], ['{', 'punctuation.section.block.begin'], ['fuel', 'variable.other'], ['landing_error', 'variable.other.property.key'],
    ['=', 'keyword.operator.assignment'], ['norm', 'support.function.builtin'], ['(', 'punctuation.section.arguments.begin'],
    ['final', 'support.function.builtin'], ['(', 'punctuation.section.arguments.begin'], ['r', 'variable.other'], [')', 'punctuation.section.arguments.end'],
    [')', 'punctuation.section.arguments.end'], ['}', 'punctuation.section.block.end'],
    ['}', 'punctuation.section.block.end'],
  ], [['step', 'meta.block.simulation'], ['pid', 'meta.block.simulation']]);
  await check('truth my_model', [['truth', 'keyword.other.truth'], ['my_model', 'entity.name.type.model']]);
});

test('v2: campaigns and sweeps', async () => {
  await check('campaign Fig7Dispersed {\n    simulation Fig7Loop\n    runs = 500\n    disperse { Lander.thrust_min ~ uniform(-5 %, 5 %) }\n}', [
    ['campaign', 'storage.type.campaign'], ['Fig7Dispersed', 'entity.name.type.campaign'], ['{', 'punctuation.section.block.begin'],
    ['simulation', 'keyword.other.simulation'], ['Fig7Loop', 'entity.name.type.simulation'],
    ['runs', 'variable.other.property.key'], ['=', 'keyword.operator.assignment'], ['500', 'constant.numeric'],
    ['disperse', 'keyword.other.disperse'], ['{', 'punctuation.section.block.begin'], ['Lander', 'variable.other.object'], ['.', 'punctuation.accessor'],
    ['thrust_min', 'variable.other.property'], ['~', 'keyword.operator.distribution'], ['uniform', 'support.function.distribution'],
    ['(', 'punctuation.section.arguments.begin'], ['-', 'keyword.operator.arithmetic'], ['5', 'constant.numeric'], ['%', 'keyword.other.unit'],
    [',', 'punctuation.separator.comma'], ['5', 'constant.numeric'], ['%', 'keyword.other.unit'], [')', 'punctuation.section.arguments.end'],
    ['}', 'punctuation.section.block.end'], ['}', 'punctuation.section.block.end'],
  ], [['runs', 'meta.block.campaign']]);
  await check('sweep Fig7Sensitivity {\n    vary Lander.thrust_max by [-10 %, 10 %]\n}', [
    ['sweep', 'storage.type.sweep'], ['Fig7Sensitivity', 'entity.name.type.sweep'], ['{', 'punctuation.section.block.begin'],
    ['vary', 'keyword.other.vary'], ['Lander', 'variable.other.object'], ['.', 'punctuation.accessor'], ['thrust_max', 'variable.other.property'],
    ['by', 'keyword.other.by'], ['[', 'punctuation.section.brackets.begin'], ['-', 'keyword.operator.arithmetic'], ['10', 'constant.numeric'],
    ['%', 'keyword.other.unit'], [',', 'punctuation.separator.comma'], ['10', 'constant.numeric'], ['%', 'keyword.other.unit'],
    [']', 'punctuation.section.brackets.end'], ['}', 'punctuation.section.block.end'],
  ], [['vary', 'meta.block.sweep']]);
  // `by` and `vary` are names outside their statement.
  await check('by = vary', [['by', 'variable.other'], ['=', 'keyword.operator.comparison'], ['vary', 'variable.other']]);
});

test('item keywords while typing (no name yet)', async () => {
  for (const kw of ['body', 'vehicle', 'model', 'def', 'mission', 'table', 'simulation', 'campaign', 'sweep']) {
    await check(kw, [[kw, `storage.type.${kw}`]]);
  }
});

test('characters and operators outside the language are invalid', async () => {
  await check('x == 1', [['x', 'variable.other'], ['==', 'invalid.illegal.operator'], ['1', 'constant.numeric']]);
  await check('a != b', [['a', 'variable.other'], ['!=', 'invalid.illegal.operator'], ['b', 'variable.other']]);
  await check('$ ρ #', [['$', 'invalid.illegal.character'], ['ρ', 'invalid.illegal.character'], ['#', 'invalid.illegal.character']]);
  await check('f(a) ) ]', [
    ['f', 'entity.name.function.call'], ['(', 'punctuation.section.arguments.begin'], ['a', 'variable.other'], [')', 'punctuation.section.arguments.end'],
    [')', 'invalid.illegal.unmatched'], [']', 'invalid.illegal.unmatched'],
  ]);
});

// --- 2. Every token class is asserted ------------------------------------------------------

/** Every scope name the grammar can give a token (names with `$1` expanded over their keywords). */
function grammarScopes() {
  const grammar = JSON.parse(fs.readFileSync(path.join(ROOT, 'syntaxes', 'descent.tmLanguage.json'), 'utf8'));
  const names = new Set();
  const expand = (name, rule) => {
    if (!name.includes('$1')) return [name];
    // `$1` is the rule's first group, always a list of words: `\\b(body|vehicle)…`.
    const words = /\(((?:[a-z]+\|)*[a-z]+)\)/.exec(rule.match ?? rule.begin);
    assert.ok(words, `cannot expand ${name}`);
    return words[1].split('|').map((w) => name.replace('$1', w));
  };
  const walk = (rule) => {
    for (const key of ['name', 'contentName']) if (rule[key]) expand(rule[key], rule).forEach((n) => names.add(n));
    for (const key of ['captures', 'beginCaptures', 'endCaptures']) {
      for (const capture of Object.values(rule[key] ?? {})) {
        if (capture.name) expand(capture.name, rule).forEach((n) => names.add(n));
        (capture.patterns ?? []).forEach(walk);
      }
    }
    (rule.patterns ?? []).forEach(walk);
  };
  grammar.patterns.forEach(walk);
  Object.values(grammar.repository).forEach(walk);
  return names;
}

test('every scope the grammar defines is asserted by a snippet', async (t) => {
  // Runs after the snippet tests above (node:test runs a file's tests in order).
  const scopes = grammarScopes();
  assert.ok(scopes.size > 100, `only ${scopes.size} scopes found`);
  const missing = [...scopes].filter((s) => !asserted.has(s)).sort();
  assert.deepEqual(missing, [], 'scopes no snippet asserts');
  const unknown = [...asserted].filter((s) => !scopes.has(s)).sort();
  assert.deepEqual(unknown, [], 'asserted scopes the grammar does not define');
  t.diagnostic(`${scopes.size} scopes, each asserted at least once`);
});

// --- 3. Shipped files --------------------------------------------------------------------

/** `.descent` files under `dir`, recursively, sorted. */
function descentFiles(dir) {
  if (!fs.existsSync(dir)) return [];
  return fs.readdirSync(dir, { withFileTypes: true }).flatMap((entry) => {
    const full = path.join(dir, entry.name);
    if (entry.isDirectory()) return descentFiles(full);
    return entry.name.endsWith('.descent') ? [full] : [];
  }).sort();
}

const SHIPPED = [
  ...descentFiles(path.join(REPO, 'missions')),
  path.join(REPO, 'compiler', 'src', 'prelude.descent'),
].filter((f) => fs.existsSync(f));
const FIXTURES = descentFiles(path.join(ROOT, 'test', 'fixtures'));

test('every line of every shipped .descent file tokenizes without an invalid scope', async (t) => {
  assert.ok(SHIPPED.length >= 10, `found only ${SHIPPED.length} shipped files under ${REPO}`);
  const grammar = await loadGrammar();
  let lines = 0;
  for (const file of [...SHIPPED, ...FIXTURES]) {
    const rel = path.relative(REPO, file);
    const { lines: tokenized, stack } = tokenize(grammar, fs.readFileSync(file, 'utf8'));
    lines += tokenized.length;
    for (const token of tokenized.flat()) {
      const bad = token.scopes.find((s) => s.startsWith('invalid'));
      assert.equal(bad, undefined, `${rel}:${token.line}:${token.column}: ${JSON.stringify(token.text)} is ${bad}`);
      if (token.text.trim() !== '') {
        assert.ok(token.scopes.length > 1, `${rel}:${token.line}:${token.column}: ${JSON.stringify(token.text)} has no scope`);
      }
    }
    // Every block, call, vector and parameter list the grammar opened is closed again.
    assert.equal(stack.depth, 1, `${rel}: the grammar ends inside a rule (depth ${stack.depth})`);
  }
  t.diagnostic(`${SHIPPED.length + FIXTURES.length} files, ${lines} lines`);
});

// --- 4. Agreement with the compiler --------------------------------------------------------

/** Facts from the real parser, written by the Rust test (tests/tests/vscode_extension.rs). */
const FACTS = process.env.DESCENT_LANGUAGE_FACTS
  ? JSON.parse(fs.readFileSync(process.env.DESCENT_LANGUAGE_FACTS, 'utf8'))
  : null;
const NO_FACTS = 'run through `cargo test -p descent-tests --test vscode_extension` to compare with the parser';

/** The innermost scope of the first token with text `word` in `src`. */
async function scopeOf(src, word) {
  const token = (await tokens(src)).find((t) => t.text === word);
  assert.ok(token, `no token ${JSON.stringify(word)} in ${JSON.stringify(src)}`);
  return token.scopes[token.scopes.length - 1];
}

test('the compiler\'s built-in functions and the prelude\'s names are highlighted as such', async (t) => {
  if (FACTS === null) return t.skip(NO_FACTS);
  const builtins = FACTS.builtins;
  const prelude = path.join(REPO, 'compiler', 'src', 'prelude.descent');
  assert.ok(fs.existsSync(prelude), `${prelude} not found`);
  assert.ok(builtins.length >= 20, `only ${builtins.length} built-ins found`);
  for (const name of builtins) {
    assert.equal(await scopeOf(`x = ${name}(y)`, name), `support.function.builtin${S}`, name);
  }
  const text = fs.readFileSync(prelude, 'utf8');
  const defs = [...text.matchAll(/^def ([A-Za-z_]\w*)/gm)].map((m) => m[1]);
  const consts = [...text.matchAll(/^const ([A-Za-z_]\w*)/gm)].map((m) => m[1]);
  const models = [...text.matchAll(/^model ([A-Za-z_]\w*)/gm)].map((m) => m[1]);
  assert.ok(defs.length > 0 && consts.length > 0 && models.length > 0, 'prelude items not found');
  for (const name of defs) assert.equal(await scopeOf(`x = ${name}(y)`, name), `support.function.prelude${S}`, name);
  for (const name of consts) assert.equal(await scopeOf(`x = 2 * ${name}`, name), `support.constant.prelude${S}`, name);
  for (const name of models) assert.equal(await scopeOf(`model ${name}(g = 1)`, name), `entity.name.type.model${S}`, name);
  t.diagnostic(`${builtins.length} built-ins, ${defs.length} prelude functions, ${consts.length} constants, ${models.length} models`);
});


/**
 * A sample for each word the parser reserves (dsl::KEYWORDS), and for the words that are
 * keywords only in their statement (`initial {`, `subject to`, `guess {`).
 */
const KEYWORD_SAMPLES = {
  import: 'import "a.descent"', units: 'units nondimensional', const: 'const a = 1', body: 'body B { }', vehicle: 'vehicle V { }',
  model: 'model m { }', def: 'def f(x) = x', mission: 'mission M { }', param: 'param g: vec3', state: 'state r: vec3',
  control: 'control T: vec3', let: 'let a = 1', der: 'der r = v', output: 'output fuel = 1', frame: 'frame up = z',
  input: 'input r0 = 1', minimize: 'minimize fuel', maximize: 'maximize fuel', then: 'then minimize fuel',
  subject: 'subject to { }', to: 'subject to { }', horizon: 'horizon { }', convexify: 'convexify lossless', solver: 'solver { }',
  during: 'during 0% .. 50% { }', and: 'a and b', or: 'a or b', in: 'a in b .. c', initial: 'initial { }', final: 'final { }',
  guess: 'guess { }', table: 'table W(h: m) -> scalar[m/s] { 0 m => 1   1 m => 2 }', simulation: 'simulation S { }',
  campaign: 'campaign C { }', sweep: 'sweep W { }',
};

test('every reserved word of the parser is highlighted as a keyword', async (t) => {
  if (FACTS === null) return t.skip(NO_FACTS);
  assert.ok(FACTS.keywords.length >= 20, 'too few keywords in the facts');
  for (const word of FACTS.keywords) {
    const sample = KEYWORD_SAMPLES[word];
    assert.ok(sample, `the parser reserves \`${word}\`: add it to the grammar and to KEYWORD_SAMPLES`);
    assert.match(await scopeOf(sample, word), /^(keyword|storage\.type)\./, `${word} in ${JSON.stringify(sample)}`);
  }
  t.diagnostic(`${FACTS.keywords.length} keywords`);
});

test('every unit of the parser is highlighted as a unit after a literal', async (t) => {
  if (FACTS === null) return t.skip(NO_FACTS);
  assert.ok(FACTS.units.length >= 20, 'too few units in the facts');
  for (const unit of FACTS.units) {
    assert.equal(await scopeOf(`const a = 2 ${unit}`, unit), `keyword.other.unit${S}`, unit);
    assert.equal(await scopeOf(`const a = [1, 2] m/${unit}^2`, `m/${unit}^2`), `keyword.other.unit${S}`, unit);
    assert.equal(await scopeOf(`param a: vec3[${unit}*s]`, `${unit}*s`), `keyword.other.unit${S}`, unit);
  }
  t.diagnostic(`${FACTS.units.length} units`);
});

test('the unit tokens of the shipped files are exactly the units the parser reads', async (t) => {
  if (FACTS === null) return t.skip(NO_FACTS);
  assert.ok(FACTS.files.length >= 10, 'too few files in the facts');
  const grammar = await loadGrammar();
  let count = 0;
  for (const { path: rel, units } of FACTS.files) {
    const text = fs.readFileSync(path.join(REPO, rel), 'utf8');
    const { lines } = tokenize(grammar, text);
    // Byte offsets (the parser's spans) of every unit token: where each line starts, in bytes.
    const parts = text.split(/(\r?\n)/);
    const sourceLines = parts.filter((_, i) => i % 2 === 0);
    const lineStarts = [];
    for (let i = 0, offset = 0; i < parts.length; i += 2) {
      lineStarts.push(offset);
      offset += Buffer.byteLength(parts[i], 'utf8') + Buffer.byteLength(parts[i + 1] ?? '', 'utf8');
    }
    const highlighted = lines.flat()
      .filter((tok) => tok.scopes[tok.scopes.length - 1] === `keyword.other.unit${S}`)
      .map((tok) => {
        const line = sourceLines[tok.line - 1];
        const start = lineStarts[tok.line - 1] + Buffer.byteLength(line.slice(0, tok.column - 1), 'utf8');
        return [start, start + Buffer.byteLength(tok.text, 'utf8')];
      });
    assert.deepEqual(highlighted, units, `${rel}: unit tokens (left) against the parser's unit spans (right)`);
    count += units.length;
  }
  assert.ok(count > 100, `only ${count} units in the shipped files`);
  t.diagnostic(`${count} units in ${FACTS.files.length} files`);
});
