-- End-to-end check of `wmm lsp` with a real editor: headless Neovim (its built-in LSP client,
-- configured by editors/nvim/wmm.lua) opens a mission with a mistake, reads the diagnostics
-- back, hovers, asks for the quick fix and applies it (Neovim sends the edit as incremental
-- changes), and waits for the diagnostics to clear.
--
--     WMM=target/release/wmm MISSION=path/to/bad.wmm \
--       nvim --headless -u NONE -i NONE -c 'luafile tools/nvim_lsp_check.lua'
--
-- MISSION's first unknown transition target must have a "did you mean" fix. Exits 0 when every
-- step holds, 1 with what failed.
local function fail(msg)
  io.stderr:write('nvim_lsp_check: ' .. msg .. '\n')
  vim.cmd('cquit 1')
end

local function run()
  local root = vim.fn.fnamemodify(debug.getinfo(1, 'S').source:sub(2), ':p:h:h')
  package.path = root .. '/editors/nvim/?.lua;' .. package.path
  local wmm = assert(os.getenv('WMM'), 'WMM is not set')
  local mission = assert(os.getenv('MISSION'), 'MISSION is not set')
  require('wmm').setup({ cmd = { vim.fn.fnamemodify(wmm, ':p'), 'lsp' } })
  vim.cmd('edit ' .. vim.fn.fnameescape(mission))
  if vim.bo.filetype ~= 'wmm' then
    return fail('the filetype is ' .. vim.bo.filetype)
  end

  -- The diagnostics Neovim received, with the server's code and range.
  local function unknown()
    for _, d in ipairs(vim.diagnostic.get(0)) do
      if d.code == 'wmm::check::unknown_task' then
        return d
      end
    end
  end
  if not vim.wait(20000, function() return unknown() ~= nil end, 20) then
    return fail('no unknown_task diagnostic arrived; got ' .. vim.inspect(vim.diagnostic.get(0)))
  end
  local d = unknown()
  local line = vim.api.nvim_buf_get_lines(0, d.lnum, d.lnum + 1, false)[1]
  local target = line:sub(d.col + 1, d.end_col)
  print(string.format('diagnostic %s at %d:%d-%d (`%s`): %s', d.code, d.lnum + 1, d.col + 1,
    d.end_col + 1, target, d.message:gsub('\n', ' | ')))
  if not line:find('-> ' .. target, 1, true) then
    return fail('the range does not cover the target: `' .. target .. '` in `' .. line .. '`')
  end

  -- Hover over the `trapezoid` keyword: its grammar rule from docs/language.md.
  local trapezoid = nil
  for k, l in ipairs(vim.api.nvim_buf_get_lines(0, 0, -1, false)) do
    local c = l:find('trapezoid', 1, true)
    if c and not trapezoid then
      trapezoid = { line = k - 1, character = c }
    end
  end
  local hover = vim.lsp.buf_request_sync(0, 'textDocument/hover', {
    textDocument = vim.lsp.util.make_text_document_params(),
    position = trapezoid,
  }, 10000)
  local text = ''
  for _, r in pairs(hover or {}) do
    if r.result then
      text = r.result.contents.value
    end
  end
  if not text:find('"trapezoid"', 1, true) then
    return fail('hover: ' .. vim.inspect(hover))
  end
  print('hover on `trapezoid`: ' .. text:gsub('\n', ' '):sub(1, 90))

  -- The quick fix, applied as Neovim applies a code action's edit.
  local actions = vim.lsp.buf_request_sync(0, 'textDocument/codeAction', {
    textDocument = vim.lsp.util.make_text_document_params(),
    -- The diagnostic's range (ASCII: Neovim's byte columns are UTF-16 units).
    range = {
      start = { line = d.lnum, character = d.col },
      ['end'] = { line = d.end_lnum, character = d.end_col },
    },
    context = { diagnostics = {} },
  }, 10000)
  local action = nil
  for _, r in pairs(actions or {}) do
    for _, a in ipairs(r.result or {}) do
      action = action or a
    end
  end
  if not action then
    return fail('no code action: ' .. vim.inspect(actions))
  end
  print('code action: ' .. action.title)
  vim.lsp.util.apply_workspace_edit(action.edit, 'utf-16')
  local fixed = vim.api.nvim_buf_get_lines(0, d.lnum, d.lnum + 1, false)[1]
  print('after the fix: ' .. vim.trim(fixed))
  if not vim.wait(20000, function() return unknown() == nil end, 20) then
    return fail('the diagnostic stayed after the fix: ' .. vim.inspect(vim.diagnostic.get(0)))
  end
  print(string.format('diagnostics after the fix: %d', #vim.diagnostic.get(0)))
  vim.cmd('qall!')
end

local ok, err = pcall(run)
if not ok then
  fail(tostring(err))
end
