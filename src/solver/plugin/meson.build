# src/solver/plugin: the example solver mod "biharmonic" -- built from solver_abi.h and
# the C library alone, as an out-of-tree plugin is (docs/solver-mods.md), and installed
# where morphtable finds it by name: $libdir/morphtable/solvers/biharmonic.so, so that
# `morphtable --solver biharmonic` works after `meson install`. Hidden visibility leaves
# one exported symbol, morphtable_solver_entry.
solver_plugin_biharmonic = shared_module('biharmonic', 'biharmonic.c',
  name_prefix : '',
  include_directories : include_directories('..'),
  dependencies : [m_dep],
  gnu_symbol_visibility : 'hidden',
  install : true,
  install_dir : mt_solver_dir)
