-- Neovim's built-in LSP client (0.7+) against `descent lsp`, run headless by tests/lsp.rs.
-- Environment: DESCENT_BIN (the binary), DESCENT_FILE (a copy of quickstart.descent),
-- DESCENT_OUT (where the results go, one `key<TAB>value` line each), DESCENT_FIG7
-- (missions/acikmese2007_fig7.descent, opened as is, not changed).
local bin, file, out_path = os.getenv('DESCENT_BIN'), os.getenv('DESCENT_FILE'), os.getenv('DESCENT_OUT')
local lines = {}
local function emit(key, value) table.insert(lines, key .. '\t' .. tostring(value):gsub('\n', '\\n')) end
local function finish()
  local f = io.open(out_path, 'w'); f:write(table.concat(lines, '\n') .. '\n'); f:close()
  vim.cmd('qall!')
end

local published = 0
local last = {}
vim.cmd('edit ' .. file)
local buf = vim.api.nvim_get_current_buf()
local id = vim.lsp.start_client({
  cmd = { bin, 'lsp' },
  root_dir = vim.fn.fnamemodify(file, ':h'),
  flags = { debounce_text_changes = 0 },
  handlers = {
    ['textDocument/publishDiagnostics'] = function(err, result, ctx, config)
      published = published + 1
      last = result.diagnostics
      return vim.lsp.diagnostic.on_publish_diagnostics(err, result, ctx, config)
    end,
  },
})
vim.lsp.buf_attach_client(buf, id)

local function wait_published(n)
  return vim.wait(30000, function() return published >= n end, 20)
end

if not wait_published(1) then emit('error', 'no diagnostics published on open'); return finish() end
emit('open_diagnostics', #last)

-- Introduce the misspelling on the line of `Lander.thrust_max`.
local text = vim.api.nvim_buf_get_lines(buf, 0, -1, false)
local row
for i, l in ipairs(text) do if l:find('Lander.thrust_max', 1, true) then row = i - 1; break end end
local original = text[row + 1]
local broken = original:gsub('thrust_max', 'thrust_mx', 1)
vim.api.nvim_buf_set_lines(buf, row, row + 1, false, { broken })
if not wait_published(2) then emit('error', 'no diagnostics after the change'); return finish() end
for _, d in ipairs(last) do emit('diagnostic', d.code .. ' ' .. d.message) end

local col = broken:find('thrust_mx', 1, true) -- 1-based, ASCII line
local actions = vim.lsp.buf_request_sync(buf, 'textDocument/codeAction', {
  textDocument = { uri = vim.uri_from_bufnr(buf) },
  range = { start = { line = row, character = col }, ['end'] = { line = row, character = col } },
  context = { diagnostics = {} },
}, 10000)
for _, r in pairs(actions or {}) do
  for _, a in ipairs(r.result or {}) do emit('action', a.title) end
end

vim.api.nvim_buf_set_lines(buf, row, row + 1, false, { original })
if not wait_published(3) then emit('error', 'no diagnostics after the fix'); return finish() end
emit('fixed_diagnostics', #last)

local hover = vim.lsp.buf_request_sync(buf, 'textDocument/hover', {
  textDocument = { uri = vim.uri_from_bufnr(buf) },
  position = { line = row, character = col + 2 },
}, 10000)
for _, r in pairs(hover or {}) do
  if r.result then emit('hover', r.result.contents.value) end
end

-- The definition of `glide_slope` (a prelude `def`): jump to it as `gd` would, in a
-- buffer Neovim marks read-only.
local function definition(b, line, character)
  local r = vim.lsp.buf_request_sync(b, 'textDocument/definition', {
    textDocument = { uri = vim.uri_from_bufnr(b) },
    position = { line = line, character = character },
  }, 10000)
  for _, x in pairs(r or {}) do
    if x.result then return x.result[1] or x.result end
  end
end
text = vim.api.nvim_buf_get_lines(buf, 0, -1, false)
for i, l in ipairs(text) do
  local c = l:find('glide_slope(', 1, true)
  if c then
    local loc = definition(buf, i - 1, c)
    if not loc then emit('error', 'no definition of glide_slope'); return finish() end
    vim.lsp.util.jump_to_location(loc, 'utf-16')
    local here = vim.api.nvim_get_current_line()
    emit('prelude_file', vim.fn.fnamemodify(vim.api.nvim_buf_get_name(0), ':t'))
    emit('prelude_line', here)
    emit('prelude_readonly', tostring(vim.bo.readonly))
    break
  end
end

-- Definition of `MSL` in Fig. 7 lands in missions/lib/mars.descent.
vim.cmd('edit ' .. os.getenv('DESCENT_FIG7'))
local fig7 = vim.api.nvim_get_current_buf()
vim.lsp.buf_attach_client(fig7, id)
text = vim.api.nvim_buf_get_lines(fig7, 0, -1, false)
for i, l in ipairs(text) do
  local c = l:find('MSL.', 1, true)
  if c then
    local loc = definition(fig7, i - 1, c)
    if not loc then emit('error', 'no definition of MSL'); return finish() end
    vim.lsp.util.jump_to_location(loc, 'utf-16')
    emit('msl_file', vim.api.nvim_buf_get_name(0))
    emit('msl_line', vim.api.nvim_get_current_line())
    break
  end
end
finish()
