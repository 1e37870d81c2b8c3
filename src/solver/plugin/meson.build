# src/solver/plugin: the example solver mod -- the built-in laplacian solver as a
# shared object behind the plugin ABI (solver_abi.h), loaded with --solver-plugin.
# Hidden visibility and --exclude-libs leave one exported symbol,
# morphtable_solver_entry, so nothing in it can clash with the host or another mod.
plugin_link_args = cc.get_supported_link_arguments(['-Wl,--exclude-libs,ALL'])
solver_plugin_laplacian = shared_module('morphtable-solver-laplacian',
  'laplacian_plugin.c',
  name_prefix : '',
  include_directories : inc,
  dependencies : [mt_dep],
  gnu_symbol_visibility : 'hidden',
  link_args : plugin_link_args,
  install : true,
  install_dir : get_option('libdir') / 'morphtable' / 'solvers')
