-- Neovim (0.7 or newer) for wmm missions: `*.wmm` files get the `wmm` filetype and `wmm lsp`
-- as their language server (diagnostics, hover, completion, go to definition, references,
-- rename, quick fixes, formatting), through Neovim's built-in LSP client.
--
-- In init.lua, with this folder on 'runtimepath' (or this file copied under lua/):
--     require('wmm').setup()                      -- `wmm` on PATH
--     require('wmm').setup({ cmd = { '/path/to/wmm', 'lsp' } })
local M = {}

function M.setup(opts)
  opts = opts or {}
  local cmd = opts.cmd or { 'wmm', 'lsp' }
  local group = vim.api.nvim_create_augroup('wmm', { clear = true })
  vim.api.nvim_create_autocmd({ 'BufRead', 'BufNewFile' }, {
    group = group,
    pattern = '*.wmm',
    callback = function(args)
      vim.bo[args.buf].filetype = 'wmm'
    end,
  })
  vim.api.nvim_create_autocmd('FileType', {
    group = group,
    pattern = 'wmm',
    callback = function(args)
      vim.bo[args.buf].commentstring = '// %s'
      if M.client_id == nil or vim.lsp.get_client_by_id(M.client_id) == nil then
        M.client_id = vim.lsp.start_client({
          name = 'wmm',
          cmd = cmd,
          root_dir = vim.fn.getcwd(),
          init_options = opts.init_options,
        })
      end
      if M.client_id then
        vim.lsp.buf_attach_client(args.buf, M.client_id)
      end
    end,
  })
end

return M
